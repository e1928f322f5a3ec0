"""The frames as values and their byte layout: type | payload | CRC-16 (before COBS).

`parse_raw` reads one raw frame, `frame_payload` lays one out; `MAX_RAW_FRAME` / `MAX_BLOCK` bound them.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Union

from .cobs_crc import crc16
from .codes import FrameType
from .errors import BadLengthError, CrcError, LengthError, UnknownTypeError

MAX_RAW_FRAME = 64  # type | payload | crc
MAX_BLOCK = MAX_RAW_FRAME + 1  # COBS adds one byte for frames under 254 bytes (delimiter excluded)


@dataclass(frozen=True, slots=True)
class AccelInfo:
    addr: int = 0  # I2C address, 0 = not found
    id: int = 0
    odr_hz: int = 0
    fs_g: int = 0
    lsb_per_g: float = 0.0


@dataclass(frozen=True, slots=True)
class GyroInfo:
    addr: int = 0
    whoami: int = 0
    odr_hz: int = 0
    fs_dps: int = 0
    lsb_per_dps: float = 0.0


@dataclass(frozen=True, slots=True)
class MagInfo:
    addr: int = 0
    id: int = 0
    odr_chz: int = 0  # centi-Hz
    fs_mgauss: int = 0
    lsb_per_gauss_xy: float = 0.0
    lsb_per_gauss_z: float = 0.0


@dataclass(frozen=True, slots=True)
class InfoFrame:
    protocol_version: int
    fw_version: tuple[int, int, int]
    streaming: bool
    sample_rate_hz: int
    baud: int
    accel: AccelInfo = field(default_factory=AccelInfo)
    gyro: GyroInfo = field(default_factory=GyroInfo)
    mag: MagInfo = field(default_factory=MagInfo)

    @property
    def has_accel(self) -> bool:
        return self.accel.addr != 0 and self.accel.lsb_per_g > 0

    @property
    def has_gyro(self) -> bool:
        return self.gyro.addr != 0 and self.gyro.lsb_per_dps > 0

    @property
    def has_mag(self) -> bool:
        return self.mag.addr != 0 and self.mag.lsb_per_gauss_xy > 0 and self.mag.lsb_per_gauss_z > 0


@dataclass(frozen=True, slots=True)
class SampleFrame:
    seq: int  # u16 as sent
    t_us: int  # u32 as sent
    accel: tuple[int, int, int]  # raw counts
    gyro: tuple[int, int, int]
    mag: tuple[int, int, int]  # x, y, z
    flags: int = 0


@dataclass(frozen=True, slots=True)
class AckFrame:
    command: int
    status: int


@dataclass(frozen=True, slots=True)
class CommandFrame:
    """A host -> device command; target and value only for SET_ODR / SET_FS."""

    command: int
    target: int | None = None
    value: int | None = None


Frame = Union[InfoFrame, SampleFrame, AckFrame, CommandFrame]

_INFO = struct.Struct("<B3BBHI" "BBHHf" "BBHHf" "BBHHff")
_SAMPLE = struct.Struct("<HI3h3h3hB")
_ACK = struct.Struct("<BB")
_SET = struct.Struct("<BH")
_CRC = struct.Struct("<H")
_T_INFO, _T_SAMPLE, _T_ACK = 0x01, 0x02, 0x03
DEVICE_TYPES = frozenset({FrameType.INFO, FrameType.SAMPLE, FrameType.ACK})
HOST_TYPES = frozenset({FrameType.GET_INFO, FrameType.START, FrameType.STOP, FrameType.SET_ODR,
                        FrameType.SET_FS})
PAYLOAD_LENGTHS = {FrameType.INFO: 45, FrameType.SAMPLE: 25, FrameType.ACK: 2, FrameType.GET_INFO: 0,
                   FrameType.START: 0, FrameType.STOP: 0, FrameType.SET_ODR: 3, FrameType.SET_FS: 3}


def parse_raw(raw: bytes, types: frozenset = DEVICE_TYPES) -> Frame:
    """type | payload | crc -> Frame. Raises LengthError, CrcError, UnknownTypeError, BadLengthError."""
    if len(raw) < 3:
        raise LengthError(f"{len(raw)} bytes: shorter than type + CRC")
    if len(raw) > MAX_RAW_FRAME:
        raise LengthError(f"{len(raw)} bytes: longer than {MAX_RAW_FRAME}")
    body = raw[:-2]
    if crc16(body) != _CRC.unpack_from(raw, len(raw) - 2)[0]:
        raise CrcError("CRC mismatch")
    t = body[0]
    payload = body[1:]
    if t not in types:
        raise UnknownTypeError(f"type {t:#04x}")
    if len(payload) != PAYLOAD_LENGTHS[t]:
        raise BadLengthError(f"type {t:#04x} with {len(payload)} payload bytes")
    if t == _T_SAMPLE:
        v = _SAMPLE.unpack(payload)
        return SampleFrame(v[0], v[1], v[2:5], v[5:8], v[8:11], v[11])
    if t == _T_INFO:
        v = _INFO.unpack(payload)
        return InfoFrame(v[0], (v[1], v[2], v[3]), bool(v[4]), v[5], v[6],
                         AccelInfo(*v[7:12]), GyroInfo(*v[12:17]), MagInfo(*v[17:23]))
    if t == _T_ACK:
        return AckFrame(*_ACK.unpack(payload))
    if t in (FrameType.SET_ODR, FrameType.SET_FS):
        target, value = _SET.unpack(payload)
        return CommandFrame(t, target, value)
    return CommandFrame(t)


def _u16(name: str, value: int) -> int:
    if not isinstance(value, int) or not 0 <= value <= 0xFFFF:
        raise ValueError(f"{name} must be an integer 0..65535, got {value!r}")
    return value


def _set_payload(target: int, value: int) -> bytes:
    if not isinstance(target, int) or not 0 <= target <= 0xFF:
        raise ValueError(f"target must be an integer 0..255, got {target!r}")
    return _SET.pack(target, _u16("value", value))


def frame_payload(frame: Frame) -> tuple[int, bytes]:
    """(type byte, payload) of a frame. Raises ValueError (struct.error) for out-of-range fields."""
    try:
        if isinstance(frame, SampleFrame):
            return _T_SAMPLE, _SAMPLE.pack(frame.seq, frame.t_us, *frame.accel, *frame.gyro, *frame.mag,
                                           frame.flags)
        if isinstance(frame, InfoFrame):
            a, g, m = frame.accel, frame.gyro, frame.mag
            return _T_INFO, _INFO.pack(
                frame.protocol_version, *frame.fw_version, int(frame.streaming), frame.sample_rate_hz,
                frame.baud, a.addr, a.id, a.odr_hz, a.fs_g, a.lsb_per_g, g.addr, g.whoami, g.odr_hz,
                g.fs_dps, g.lsb_per_dps, m.addr, m.id, m.odr_chz, m.fs_mgauss, m.lsb_per_gauss_xy,
                m.lsb_per_gauss_z)
        if isinstance(frame, AckFrame):
            return _T_ACK, _ACK.pack(frame.command, frame.status)
        if isinstance(frame, CommandFrame):
            if frame.command in (FrameType.SET_ODR, FrameType.SET_FS):
                return frame.command, _set_payload(frame.target, frame.value)
            return frame.command, b""
    except struct.error as exc:
        raise ValueError(f"{frame!r}: {exc}") from None
    raise ValueError(f"not a frame: {frame!r}")
