"""Tell the serial formats apart from the first bytes, and decode any of them to ImuSample.

Formats:

- `protocol_v1`: binary COBS frames (firmware/PROTOCOL.md), see `protocol_v1.py`.
- `thesis_lines`: the thesis firmware's (and the legacy build's) `w x y z` lines, see
  `thesis_lines.py`. They carry no time: `t_s` is the arrival time the caller passes to `feed`.
- `csv`: plain CSV text, defined here:

      # comment lines start with '#' (the legacy firmware prints diagnostics like this)
      t,ax,ay,az,gx,gy,gz,mx,my,mz          <- optional header: any line starting with "t,"
      12.005,0.12,-0.03,9.79,0.001,-0.002,0.0,21.5,-3.2,-40.1
      12.010,0.12,-0.03,9.79,0.001,-0.002,0.0

  One sample a line, `t_s,ax,ay,az,gx,gy,gz[,mx,my,mz]`, ASCII, LF or CRLF line ends, in SI
  units like the recording CSV v1 rows: t in seconds (device time), a in m/s^2, g in rad/s,
  m in uT. 7 cells (no magnetometer) or 10 cells; the three mag cells may be empty (no new mag
  reading). Every number must parse as a finite float. Anything else (wrong cell count, a bad
  number, non-ASCII, a line over 256 bytes, time going backwards) is a malformed line: counted in
  `lines_rejected` and skipped, never raised. Blank lines, comments and headers are skipped.

Detection (`detect_format`): the first complete unit that is valid for one format decides it:
a delimited block that decodes as a protocol v1 frame with a good CRC, a `w x y z` line with
norm near 1, or a CSV header / sample line. Text never contains 0x00 and the line formats differ
in their separators (spaces vs commas), so one valid unit is unambiguous. Until then it returns
None (not enough data yet); `AutoDecoder` keeps buffering (bounded: the newest DETECT_WINDOW
bytes) and then replays the whole buffer into the chosen decoder.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from ..sample import ImuSample
from .protocol_v1 import FrameDecoder, FrameError, ProtocolV1Decoder, decode_block
from .thesis_lines import ThesisLineDecoder, parse_line

PROTOCOL_V1 = "protocol_v1"
THESIS_LINES = "thesis_lines"
CSV = "csv"
FORMATS = (PROTOCOL_V1, THESIS_LINES, CSV)
DETECT_WINDOW = 4096
MAX_CSV_LINE = 256


# ---------------------------------------------------------------------------------------------
# plain CSV text


def parse_csv_line(line: bytes) -> ImuSample | None:
    """One CSV sample line -> ImuSample, or None if malformed (comments and headers are None too)."""
    if len(line) > MAX_CSV_LINE:
        return None
    try:
        text = line.decode("ascii").strip()
    except UnicodeDecodeError:
        return None
    cells = text.split(",")
    if len(cells) not in (7, 10):
        return None
    try:
        values = [float(c) for c in cells[:7]]
        mag_cells = cells[7:]
        if mag_cells and all(not c.strip() for c in mag_cells):
            mag = None
        elif mag_cells:
            mx, my, mz = (float(c) for c in mag_cells)
            if not (math.isfinite(mx) and math.isfinite(my) and math.isfinite(mz)):
                return None
            mag = (mx, my, mz)
        else:
            mag = None
    except ValueError:
        return None
    if not all(math.isfinite(v) for v in values):
        return None
    t, ax, ay, az, gx, gy, gz = values
    return ImuSample(t_s=t, accel_mps2=(ax, ay, az), gyro_radps=(gx, gy, gz), mag_uT=mag)


def _is_csv_header(line: bytes) -> bool:
    return line.lstrip().startswith(b"t,")


def _is_skippable_line(line: bytes) -> bool:
    s = line.strip()
    return not s or s.startswith(b"#")


class CsvTextDecoder:
    """Sans-I/O decoder of the plain CSV text format: `feed(bytes) -> [ImuSample]`, never raises."""

    def __init__(self) -> None:
        self._buffer = bytearray()
        self._last_t: float | None = None
        self.lines_ok = 0
        self.lines_rejected = 0
        self.comments = 0
        self.headers = 0

    def stats(self) -> dict[str, int]:
        return {"lines_ok": self.lines_ok, "lines_rejected": self.lines_rejected, "comments": self.comments,
                "headers": self.headers}

    def feed(self, data: bytes) -> list[ImuSample]:
        self._buffer += data
        out: list[ImuSample] = []
        while True:
            end = self._buffer.find(b"\n")
            if end < 0:
                if len(self._buffer) > MAX_CSV_LINE:  # no line end in sight: garbage
                    self._buffer.clear()
                    self.lines_rejected += 1
                break
            line = bytes(self._buffer[:end])
            del self._buffer[:end + 1]
            if _is_skippable_line(line):
                if line.strip():
                    self.comments += 1
                continue
            if _is_csv_header(line):
                self.headers += 1
                continue
            sample = parse_csv_line(line)
            if sample is None or (self._last_t is not None and sample.t_s < self._last_t):
                self.lines_rejected += 1
                continue
            self._last_t = sample.t_s
            self.lines_ok += 1
            out.append(sample)
        return out


# ---------------------------------------------------------------------------------------------
# detection


def _has_valid_frame(data: bytes) -> bool:
    blocks = data.split(b"\x00")[:-1]  # complete blocks only (the first may be cut: it just fails)
    for block in blocks:
        if not block:
            continue
        try:
            decode_block(block)
            return True
        except FrameError:
            continue
    return False


def _text_format(data: bytes) -> str | None:
    for line in data.split(b"\n")[:-1]:
        if _is_skippable_line(line):
            continue
        if _is_csv_header(line) or parse_csv_line(line) is not None:
            return CSV
        if parse_line(line) is not None:
            return THESIS_LINES
    return None


def detect_format(first_bytes: bytes) -> str | None:
    """"protocol_v1" | "thesis_lines" | "csv", or None while the bytes do not decide yet."""
    data = bytes(first_bytes)
    if b"\x00" in data and _has_valid_frame(data):
        return PROTOCOL_V1
    return _text_format(data)


# ---------------------------------------------------------------------------------------------
# one decoder for all three


class AutoDecoder:
    """Buffers until `detect_format` decides, then delegates; `feed` returns ImuSample objects.

    `feed(data, t_s=arrival_time)`: t_s is used for formats without device time (thesis lines);
    if omitted, `clock()` is read (time.monotonic by default). Protocol v1 samples carry device
    time (widened t_us) and the widened seq; CSV samples carry the line's t.
    Never raises for any input bytes. `data_to_send()` returns bytes to write to the device
    (protocol v1's GET_INFO when SAMPLEs arrive before any INFO).
    """

    def __init__(self, clock: Callable[[], float] = time.monotonic, force_format: str | None = None) -> None:
        if force_format is not None and force_format not in FORMATS:
            raise ValueError(f"unknown format {force_format!r}; one of {FORMATS}")
        self.clock = clock
        self.format: str | None = None
        self.decoder: ProtocolV1Decoder | ThesisLineDecoder | CsvTextDecoder | None = None
        self._pending = bytearray()
        self.undetected_bytes_dropped = 0
        if force_format is not None:
            self._select(force_format)

    def _select(self, fmt: str) -> None:
        self.format = fmt
        self.decoder = {PROTOCOL_V1: ProtocolV1Decoder, THESIS_LINES: ThesisLineDecoder,
                        CSV: CsvTextDecoder}[fmt]()

    def feed(self, data: bytes, t_s: float | None = None) -> list[ImuSample]:
        if self.decoder is None:
            self._pending += data
            fmt = detect_format(self._pending)
            if fmt is None:
                if len(self._pending) > DETECT_WINDOW:
                    cut = len(self._pending) - DETECT_WINDOW
                    self.undetected_bytes_dropped += cut
                    del self._pending[:cut]
                return []
            self._select(fmt)
            data = bytes(self._pending)
            self._pending.clear()
        if self.format == THESIS_LINES:
            t = self.clock() if t_s is None else t_s
            return [ImuSample(t_s=t, quat=q) for q in self.decoder.feed(data)]
        return self.decoder.feed(data)

    def data_to_send(self) -> bytes:
        if isinstance(self.decoder, ProtocolV1Decoder):
            return self.decoder.data_to_send()
        return b""

    @property
    def sends_fused_quaternions(self) -> bool | None:
        """True for thesis lines, False for raw formats, None while undetected."""
        return None if self.format is None else self.format == THESIS_LINES

    def stats(self) -> dict[str, int]:
        d = self.decoder
        if d is None:
            return {"undetected_bytes_dropped": self.undetected_bytes_dropped}
        if isinstance(d, ThesisLineDecoder):
            base = {"lines_ok": d.lines_ok, "lines_rejected": d.lines_rejected}
        else:
            base = d.stats()
        return base | {"undetected_bytes_dropped": self.undetected_bytes_dropped}


__all__ = ["AutoDecoder", "CsvTextDecoder", "detect_format", "parse_csv_line", "FORMATS", "PROTOCOL_V1",
           "THESIS_LINES", "CSV", "FrameDecoder"]
