"""The frame check (CRC-16/CCITT-FALSE) and COBS, the byte stuffing that leaves 0x00 as the delimiter."""

from __future__ import annotations

import binascii

from .errors import CobsError


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF): the frame check."""
    return binascii.crc_hqx(data, 0xFFFF)


def cobs_encode(data: bytes) -> bytes:
    """Standard COBS; no 0x00 in the result; no trailing code byte after a final 254-byte run."""
    out = bytearray()
    segments = bytes(data).split(b"\x00")
    last = len(segments) - 1
    for i, seg in enumerate(segments):
        had_data = bool(seg)
        while len(seg) >= 254:
            out.append(0xFF)
            out += seg[:254]
            seg = seg[254:]
        if seg or i != last or not had_data:
            out.append(len(seg) + 1)
            out += seg
    return bytes(out)


def cobs_decode(block: bytes) -> bytes:
    """Inverse of `cobs_encode` (the block without its delimiter). Raises CobsError."""
    n = len(block)
    if n == 0:
        raise CobsError("empty block")
    out = bytearray()
    i = 0
    while i < n:
        code = block[i]
        if code == 0:
            raise CobsError(f"zero byte at {i}")
        end = i + code
        if end > n:
            raise CobsError(f"code byte {code:#04x} at {i} runs past the end ({n} bytes)")
        chunk = block[i + 1:end]
        if 0 in chunk:
            raise CobsError("zero byte inside a block")
        out += chunk
        i = end
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)
