"""The stream decoder: bytes -> frames, split at 0x00, bad blocks counted and skipped (sans-I/O)."""

from __future__ import annotations

from .cobs_crc import cobs_decode
from .errors import FrameError, LengthError
from .frames import DEVICE_TYPES, MAX_BLOCK, Frame, parse_raw


def decode_block(block: bytes, types: frozenset = DEVICE_TYPES) -> Frame:
    """One COBS block (no delimiter) -> Frame. Raises a FrameError subclass."""
    if len(block) > MAX_BLOCK:
        raise LengthError(f"block of {len(block)} bytes: longer than {MAX_BLOCK}")
    return parse_raw(cobs_decode(block), types)


class FrameDecoder:
    """Sans-I/O: `feed(bytes) -> [Frame]`. Never raises for any input bytes.

    `types`: the frame types this side decodes; the host decodes DEVICE_TYPES (the default), a
    simulated device HOST_TYPES. Other types with a good CRC are counted in `unknown_type`.
    Counters: frames_ok, crc_errors, cobs_errors, too_short, bad_length, unknown_type, oversize
    (blocks longer than MAX_BLOCK, discarded up to the next 0x00), bytes_discarded (bytes of all
    dropped blocks). Empty blocks (0x00 0x00) are idle line, not errors.
    """

    COUNTERS = ("frames_ok", "crc_errors", "cobs_errors", "too_short", "bad_length", "unknown_type",
                "oversize", "bytes_discarded")

    def __init__(self, types: frozenset = DEVICE_TYPES) -> None:
        self.types = frozenset(types)
        self._buffer = bytearray()
        self._skipping = False  # inside an oversize block: drop until the next 0x00
        self.frames_ok = 0
        self.crc_errors = 0
        self.cobs_errors = 0
        self.too_short = 0
        self.bad_length = 0
        self.unknown_type = 0
        self.oversize = 0
        self.bytes_discarded = 0

    @property
    def bad_blocks(self) -> int:
        """Blocks dropped for any reason (each one is a resynchronisation at the next 0x00)."""
        return (self.crc_errors + self.cobs_errors + self.too_short + self.bad_length + self.unknown_type
                + self.oversize)

    def stats(self) -> dict[str, int]:
        return {name: getattr(self, name) for name in self.COUNTERS} | {"bad_blocks": self.bad_blocks}

    def feed(self, data: bytes) -> list[Frame]:
        """Add received bytes; return the frames they completed, in order."""
        out: list[Frame] = []
        if not data:
            return out
        parts = bytes(data).split(b"\x00")
        tail = parts.pop()  # after the last delimiter: an incomplete block
        if parts:
            first = parts[0]
            if self._skipping:
                self.bytes_discarded += len(first) + 1
                self._skipping = False
                parts[0] = b""
            elif self._buffer:
                self._buffer += first
                parts[0] = bytes(self._buffer)
                self._buffer.clear()
            for block in parts:
                if block:
                    self._block(block, out)
        self._append_tail(tail)
        return out

    def _append_tail(self, tail: bytes) -> None:
        if self._skipping:
            self.bytes_discarded += len(tail)
            return
        self._buffer += tail
        if len(self._buffer) > MAX_BLOCK:
            self.oversize += 1
            self.bytes_discarded += len(self._buffer)
            self._buffer.clear()
            self._skipping = True

    def _block(self, block: bytes, out: list[Frame]) -> None:
        try:
            if len(block) > MAX_BLOCK:
                self.oversize += 1
                self.bytes_discarded += len(block) + 1
                return
            out.append(parse_raw(cobs_decode(block), self.types))
            self.frames_ok += 1
        except FrameError as exc:
            setattr(self, exc.reason, getattr(self, exc.reason) + 1)
            self.bytes_discarded += len(block) + 1
        except Exception:  # a bug must not take the pump down; count it as a bad block
            self.cobs_errors += 1
            self.bytes_discarded += len(block) + 1
