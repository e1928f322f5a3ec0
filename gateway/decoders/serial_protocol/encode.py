"""Frames to the bytes on the wire: COBS(type | payload | crc16) + 0x00; the host's commands."""

from __future__ import annotations

from .cobs_crc import cobs_encode, crc16
from .codes import FrameType
from .frames import _CRC, MAX_RAW_FRAME, Frame, _set_payload, frame_payload


def encode_raw(type_byte: int, payload: bytes = b"") -> bytes:
    """type | payload | crc16 (little-endian)."""
    if not 0 <= type_byte <= 0xFF:
        raise ValueError(f"type byte {type_byte} out of range")
    if len(payload) + 3 > MAX_RAW_FRAME:
        raise ValueError(f"payload of {len(payload)} bytes: a raw frame is at most {MAX_RAW_FRAME}")
    body = bytes([type_byte]) + bytes(payload)
    return body + _CRC.pack(crc16(body))


def encode_wire(type_byte: int, payload: bytes = b"") -> bytes:
    """COBS(type | payload | crc16) + 0x00: the bytes on the wire."""
    return cobs_encode(encode_raw(type_byte, payload)) + b"\x00"


def encode_get_info() -> bytes:
    return encode_wire(FrameType.GET_INFO)


def encode_start() -> bytes:
    return encode_wire(FrameType.START)


def encode_stop() -> bytes:
    return encode_wire(FrameType.STOP)


def encode_set_odr(target: int, value: int) -> bytes:
    """target: Target (0 rate Hz, 1 accel Hz, 2 gyro Hz, 3 mag centi-Hz)."""
    return encode_wire(FrameType.SET_ODR, _set_payload(target, value))


def encode_set_fs(target: int, value: int) -> bytes:
    """target: Target (1 accel g, 2 gyro dps, 3 mag milligauss)."""
    return encode_wire(FrameType.SET_FS, _set_payload(target, value))


def encode(frame: Frame) -> bytes:
    """Any frame -> its wire bytes (COBS + delimiter)."""
    return encode_wire(*frame_payload(frame))
