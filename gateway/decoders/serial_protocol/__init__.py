"""imuscope serial protocol v1 (firmware/PROTOCOL.md): sans-I/O framing, frames, SI conversion.

Layers, each usable on its own:

- `FrameDecoder.feed(bytes) -> [Frame]`: splits the stream at `0x00`, COBS-decodes each block,
  checks length, CRC-16/CCITT-FALSE and the payload length of the type; bad blocks are counted
  and skipped. The buffer is bounded: a block longer than a frame can be is discarded up to the
  next `0x00`. `feed` never raises for any input bytes.
- `SampleConverter.process([Frame]) -> [ImuSample]`: raw counts -> SI with the scales of the
  latest INFO; `seq` (u16) and `t_us` (u32) widened so they never wrap; gaps counted.
- `SerialProtocolDecoder.feed(bytes) -> [ImuSample]`: both together, plus `data_to_send()` for the
  GET_INFO requests it wants the I/O layer to write (sans-I/O, like python-websockets).
- Encoders: `encode_get_info()`, `encode_start()`, `encode_stop()`, `encode_set_odr(target, value)`,
  `encode_set_fs(target, value)` (host -> device); `encode(frame)` for any frame (the device's
  INFO / SAMPLE / ACK too: for tests, benchmarks and a simulator that speaks the protocol).

Policy for SAMPLEs before any INFO: they are dropped (counted in `samples_without_info`) and a
GET_INFO is requested, never converted with assumed boot defaults: a previous session may have
changed the full scales (settings last until a reset), and a wrong scale is a corrupt sample.
The firmware sends INFO at boot, and opening the port resets an UNO, so this costs nothing in
the normal case; it matters when the boot INFO was lost to noise or the board was not reset.

Exceptions (all derive from `ProtocolError`):

    ProtocolError
     +-- FrameError             a block is not a valid frame (raised by `decode_block` only)
     |    +-- CobsError         COBS decoding failed
     |    +-- CrcError          CRC mismatch
     |    +-- LengthError       shorter than type + CRC, or longer than a raw frame can be
     |    +-- BadLengthError    a known type with the wrong payload length
     |    +-- UnknownTypeError  a type this side does not decode
     +-- NoInfoError            `SampleConverter.convert` called before any INFO

`FrameDecoder.feed`, `SampleConverter.process` and `SerialProtocolDecoder.feed` catch these and
count them; they never raise for any input. Bad arguments to encoders raise ValueError.

One module per job, all re-exported here: `codes` (frame types, flags, targets, ACK statuses),
`errors`, `frames` (the frames as values and their byte layout), `cobs_crc`, `encode` (frames and
the host's commands to bytes), `frame_decoder` (bytes -> frames), `si_converter` (frames -> SI
samples), `decoder` (both together).
"""


from .cobs_crc import cobs_decode, cobs_encode, crc16
from .codes import AckStatus, Flags, FrameType, Target
from .decoder import SerialProtocolDecoder
from .encode import (encode, encode_get_info, encode_raw, encode_set_fs, encode_set_odr, encode_start, encode_stop,
                     encode_wire)
from .errors import (BadLengthError, CobsError, CrcError, FrameError, LengthError, NoInfoError, ProtocolError,
                     UnknownTypeError)
from .frame_decoder import FrameDecoder, decode_block
from .frames import (DEVICE_TYPES, HOST_TYPES, MAX_BLOCK, MAX_RAW_FRAME, PAYLOAD_LENGTHS, AccelInfo, AckFrame,
                     CommandFrame, Frame, GyroInfo, InfoFrame, MagInfo, SampleFrame, frame_payload, parse_raw)
from .si_converter import MAG_OVERFLOW, SampleConverter

__all__ = [
    "AccelInfo", "AckFrame", "AckStatus", "BadLengthError", "CobsError", "CommandFrame", "CrcError", "DEVICE_TYPES",
    "Flags", "Frame", "FrameDecoder", "FrameError", "FrameType", "GyroInfo", "HOST_TYPES", "InfoFrame",
    "LengthError", "MAG_OVERFLOW", "MAX_BLOCK", "MAX_RAW_FRAME", "MagInfo", "NoInfoError", "PAYLOAD_LENGTHS",
    "ProtocolError", "SerialProtocolDecoder", "SampleConverter", "SampleFrame", "Target", "UnknownTypeError",
    "cobs_decode", "cobs_encode", "crc16", "decode_block", "encode", "encode_get_info", "encode_raw",
    "encode_set_fs", "encode_set_odr", "encode_start", "encode_stop", "encode_wire", "frame_payload", "parse_raw",
]
