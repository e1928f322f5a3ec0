"""The thesis firmware's text lines: one quaternion a line, `w x y z`, space separated, CRLF.

e.g. `0.94 0.17 -0.26 -0.15`. The lines carry no checksum, so the decoder rejects what cannot be a
quaternion from that firmware: not four finite numbers, or a norm far from 1 (two lines merged by
a dropped byte, a digit lost). With 2 decimals the norm of a good line is within about 0.02 of 1.
"""

from __future__ import annotations

import math

from ..quaternion import normalize
from ..sample import Quaternion
from .lines import LineSplitter

MAX_LINE_BYTES = 128
NORM_TOLERANCE = 0.1


class QuaternionLineDecoder:
    def __init__(self) -> None:
        self.splitter = LineSplitter(MAX_LINE_BYTES)
        self.lines_ok = 0
        self._malformed = 0
        self.comments: list[str] = []  # the last few `# ...` lines, newest last

    @property
    def lines_rejected(self) -> int:
        """Lines that are no quaternion of this firmware: malformed, or over-long."""
        return self._malformed + self.splitter.too_long

    def stats(self) -> dict[str, int]:
        return {"lines_ok": self.lines_ok, "lines_rejected": self.lines_rejected,
                "lines_too_long": self.splitter.too_long}

    def feed(self, data: bytes) -> list[Quaternion]:
        """Add received bytes; return the quaternions of the lines they completed (normalized)."""
        out: list[Quaternion] = []
        for line in self.splitter.feed(data):
            if line.startswith(b"#"):  # the legacy firmware's diagnostics (e.g. a missing sensor)
                self.comments.append(line[1:].strip().decode("ascii", "replace"))
                del self.comments[:-8]
                continue
            q = parse_line(line)
            if q is None:
                if line.strip():
                    self._malformed += 1
            else:
                self.lines_ok += 1
                out.append(q)
        return out


def parse_line(line: bytes) -> Quaternion | None:
    """One `w x y z` line -> normalized quaternion, or None if it is not a valid one."""
    try:
        parts = line.decode("ascii").split()
    except UnicodeDecodeError:
        return None
    if len(parts) != 4:
        return None
    try:
        w, x, y, z = (float(p) for p in parts)
    except ValueError:
        return None
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(n) or abs(n - 1.0) > NORM_TOLERANCE:
        return None
    return normalize((w, x, y, z))

