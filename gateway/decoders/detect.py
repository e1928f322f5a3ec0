"""Tell the serial formats apart from the first bytes, and decode any of them to ImuSample.

Formats:

- `protocol_v1`: binary COBS frames (firmware/PROTOCOL.md), see `serial_protocol/`.
- `thesis_lines`: the thesis firmware's (and the legacy build's) `w x y z` lines, see
  `quaternion_lines.py`. They carry no time: `t_s` is the arrival time the caller passes to `feed`.
- `sketch_lines`: the Adafruit_AHRS example sketches' and MotionCal calibration sketch's `Raw:`,
  `Uni:`, `Orientation:` and `Quaternion:` lines, see `sketch_lines.py` (no time either).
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

Every text format is split into lines by the one splitter of `lines.py` (bounded line length,
over-long lines counted in `lines_too_long` and in `lines_rejected`).

Detection (`detect_format`): a format is chosen once it proves itself with a run of valid units of
its own: delimited blocks that decode as serial protocol frames (COBS, exact length and CRC-16 checked),
`w x y z` lines with norm near 1, CSV sample lines of 7 or 10 finite numbers, or sketch lines with a
known prefix and values in range (their banners and sensor details do not decide). Comments, blank
lines and `t,` headers neither count nor break a run (line noise such as `t,\x93` must not decide).
Text never contains 0x00 and the line formats differ in their separators (spaces vs commas) and
prefixes (a sketch line starts with a word and a colon, which no number does), so such a run is
unambiguous. The first format needs START_PROOF_UNITS (one: the boot INFO or the first line
is used at once); leaving a format that worked needs SWITCH_PROOF_UNITS in a row. Until a format has
proved itself, detection returns None and `AutoDecoder` keeps buffering (bounded: the newest
DETECT_WINDOW bytes), then replays the whole buffer into the chosen decoder.

After that, `AutoDecoder` keeps watching: while the chosen decoder completes no valid unit, the bytes
from its last good chunk on are kept (bounded: STALL_WINDOW); once STALL_BYTES have gathered,
detection runs on them, and if another format proves itself there (the board was reflashed, or a
valid-looking line in the noise misled the first choice) the stream switches to it
(`format_switches` in the stats) and those bytes are replayed into the new decoder. A forced format
never switches.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from operator import attrgetter

from ..outputs.csv_row import CellError, parse_sensor_cells
from ..sample import ImuSample
from .lines import LineSplitter, complete_lines
from .serial_protocol import FrameDecoder, FrameError, SerialProtocolDecoder, decode_block
from .sketch_lines import DEFAULT_EULER_ORDER, SketchLineDecoder, is_sketch_line
from .quaternion_lines import QuaternionLineDecoder, parse_line

PROTOCOL_V1 = "protocol_v1"
THESIS_LINES = "thesis_lines"
CSV = "csv"
SKETCH_LINES = "sketch_lines"
FORMATS = (PROTOCOL_V1, THESIS_LINES, CSV, SKETCH_LINES)
DETECT_WINDOW = 4096
START_PROOF_UNITS = 1  # valid frames / lines in a row that decide the first format
SWITCH_PROOF_UNITS = 2  # ... that make the stream leave a format that worked for another one
STALL_BYTES = 256  # bytes without a valid unit of the current format before another one is looked for
STALL_WINDOW = 2 * DETECT_WINDOW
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
        t, accel, gyro, mag = parse_sensor_cells(cells)
    except CellError:
        return None
    if accel is None or gyro is None:
        return None
    return ImuSample(t_s=t, accel_mps2=accel, gyro_radps=gyro, mag_uT=mag)


def _is_csv_header(line: bytes) -> bool:
    return line.lstrip().startswith(b"t,")


def _is_skippable_line(line: bytes) -> bool:
    s = line.strip()
    return not s or s.startswith(b"#")


class CsvTextDecoder:
    """Sans-I/O decoder of the plain CSV text format: `feed(bytes) -> [ImuSample]`, never raises."""

    def __init__(self) -> None:
        self.splitter = LineSplitter(MAX_CSV_LINE)
        self._last_t: float | None = None
        self.lines_ok = 0
        self._malformed = 0
        self.comments = 0
        self.headers = 0

    @property
    def lines_rejected(self) -> int:
        return self._malformed + self.splitter.too_long

    def stats(self) -> dict[str, int]:
        return {"lines_ok": self.lines_ok, "lines_rejected": self.lines_rejected, "comments": self.comments,
                "headers": self.headers, "lines_too_long": self.splitter.too_long}

    def feed(self, data: bytes) -> list[ImuSample]:
        out: list[ImuSample] = []
        for line in self.splitter.feed(data):
            if _is_skippable_line(line):
                if line.strip():
                    self.comments += 1
                continue
            if _is_csv_header(line):
                self.headers += 1
                continue
            sample = parse_csv_line(line)
            if sample is None or (self._last_t is not None and sample.t_s < self._last_t):
                self._malformed += 1
                continue
            self._last_t = sample.t_s
            self.lines_ok += 1
            out.append(sample)
        return out


# ---------------------------------------------------------------------------------------------
# detection


def _has_frame_run(data: bytes, units: int) -> bool:
    """`units` consecutive complete blocks that decode as frames (the first may be cut: it fails)."""
    run = 0
    for block in data.split(b"\x00")[:-1]:
        if not block:  # idle line
            continue
        try:
            decode_block(block)
        except FrameError:
            run = 0
            continue
        run += 1
        if run >= units:
            return True
    return False


def _line_format(line: bytes) -> str | None:
    if parse_csv_line(line) is not None:
        return CSV
    if parse_line(line) is not None:
        return THESIS_LINES
    if is_sketch_line(line):
        return SKETCH_LINES
    return None


def _text_format(data: bytes, among: tuple[str, ...], units: int) -> str | None:
    """The first line format of `among` with `units` consecutive valid lines, if any."""
    previous, run = None, 0
    for line in complete_lines(data, MAX_CSV_LINE):
        if _is_skippable_line(line) or _is_csv_header(line):
            continue
        fmt = _line_format(line)
        run = run + 1 if fmt is not None and fmt == previous else int(fmt is not None)
        previous = fmt
        if fmt in among and run >= units:
            return fmt
    return None


def detect_format(first_bytes: bytes, among: tuple[str, ...] = FORMATS,
                  units: int = START_PROOF_UNITS) -> str | None:
    """The format of `among` ("protocol_v1" | "thesis_lines" | "csv" | "sketch_lines") with `units`
    valid frames or lines in a row in the bytes, or None while none has."""
    data = bytes(first_bytes)
    if PROTOCOL_V1 in among and b"\x00" in data and _has_frame_run(data, units):
        return PROTOCOL_V1
    return _text_format(data, among, units)


# ---------------------------------------------------------------------------------------------
# one decoder for all of them


class AutoDecoder:
    """Buffers until `detect_format` decides, then delegates; `feed` returns ImuSample objects.

    `feed(data, t_s=arrival_time)`: t_s is used for formats without device time (thesis and sketch
    lines); if omitted, `clock()` is read (time.monotonic by default). `euler_order`: the order of
    the sketches' `Orientation:` angles (sketch_lines.EULER_ORDERS). Serial protocol samples carry device
    time (widened t_us) and the widened seq; CSV samples carry the line's t.
    Switches format when another one proves itself in bytes the current decoder cannot decode
    (module docstring); a new decoder starts afresh (counters, seq and time widening).
    Never raises for any input bytes. `data_to_send()` returns bytes to write to the device
    (the serial protocol's GET_INFO when SAMPLEs arrive before any INFO).
    """

    def __init__(self, clock: Callable[[], float] = time.monotonic, force_format: str | None = None,
                 euler_order: str = DEFAULT_EULER_ORDER) -> None:
        if force_format is not None and force_format not in FORMATS:
            raise ValueError(f"unknown format {force_format!r}; one of {FORMATS}")
        SketchLineDecoder(euler_order)  # (refuses an unknown order now, not at the first line)
        self.clock = clock
        self.euler_order = euler_order
        self.format: str | None = None
        self.decoder: SerialProtocolDecoder | QuaternionLineDecoder | CsvTextDecoder | SketchLineDecoder | None = None
        self._pending = bytearray()
        self.undetected_bytes_dropped = 0
        self.format_switches = 0
        self._watching = force_format is None
        self._last_good_chunk = b""  # the latest chunk that completed a valid unit of the current format
        self._stalled = bytearray()  # from that chunk on, while nothing more decodes
        if force_format is not None:
            self._select(force_format)

    def set_euler_order(self, euler_order: str) -> None:
        """The order of the sketches' `Orientation:` angles from now on (ValueError if unknown)."""
        SketchLineDecoder(euler_order)
        self.euler_order = euler_order
        if isinstance(self.decoder, SketchLineDecoder):
            self.decoder.euler_order = euler_order

    def _select(self, fmt: str) -> None:
        self.format = fmt
        if fmt == SKETCH_LINES:
            self.decoder = SketchLineDecoder(self.euler_order)
        else:
            self.decoder = {PROTOCOL_V1: SerialProtocolDecoder, THESIS_LINES: QuaternionLineDecoder,
                            CSV: CsvTextDecoder}[fmt]()
        # decoder -> the valid frames or lines it has completed
        self._units_ok = attrgetter("frames.frames_ok" if fmt == PROTOCOL_V1 else "lines_ok")
        self._last_good_chunk = b""
        self._stalled.clear()

    def feed(self, data: bytes, t_s: float | None = None) -> list[ImuSample]:
        if self.decoder is None:
            data = self._detect(data)
            if data is None:
                return []
        if not self._watching:
            return self._decode(data, t_s)
        before = self._units_ok(self.decoder)
        out = self._decode(data, t_s)
        if self._units_ok(self.decoder) == before:
            return out + self._switch_if_another_format_proves_itself(data, t_s)
        self._last_good_chunk = data
        if self._stalled:
            self._stalled.clear()
        return out

    def _detect(self, data: bytes) -> bytes | None:
        """Everything buffered once a format is chosen (the decoder is then set), else None."""
        self._pending += data
        fmt = detect_format(self._pending)
        if fmt is None:
            if len(self._pending) > DETECT_WINDOW:
                cut = len(self._pending) - DETECT_WINDOW
                self.undetected_bytes_dropped += cut
                del self._pending[:cut]
            return None
        self._select(fmt)
        data = bytes(self._pending)
        self._pending.clear()
        return data

    def _decode(self, data: bytes, t_s: float | None) -> list[ImuSample]:
        if self.format == THESIS_LINES:
            t = self.clock() if t_s is None else t_s
            return [ImuSample(t_s=t, quat=q) for q in self.decoder.feed(data)]
        if self.format == SKETCH_LINES:
            return self.decoder.feed(data, self.clock() if t_s is None else t_s)
        return self.decoder.feed(data)

    def _switch_if_another_format_proves_itself(self, data: bytes, t_s: float | None) -> list[ImuSample]:
        """Gathers the bytes the current decoder cannot use; replays them into a format proven there."""
        if not self._stalled:
            self._stalled += self._last_good_chunk  # a new format may have begun right after a good unit
        self._stalled += data
        if len(self._stalled) > STALL_WINDOW:
            del self._stalled[:len(self._stalled) - STALL_WINDOW]
        if len(self._stalled) < STALL_BYTES:
            return []
        others = tuple(f for f in FORMATS if f != self.format)
        fmt = detect_format(self._stalled, among=others, units=SWITCH_PROOF_UNITS)
        if fmt is None:
            return []
        stalled = bytes(self._stalled)
        if self.format == PROTOCOL_V1:  # text has no 0x00: it began after the last one
            stalled = stalled[stalled.rfind(b"\x00") + 1:]
        self._select(fmt)
        self.format_switches += 1
        return self.feed(stalled, t_s)

    def data_to_send(self) -> bytes:
        if isinstance(self.decoder, SerialProtocolDecoder):
            return self.decoder.data_to_send()
        return b""

    @property
    def sends_fused_quaternions(self) -> bool | None:
        """True for thesis lines and for sketch lines that carry orientation, False for raw formats,
        None while undetected."""
        if self.format == SKETCH_LINES:
            return self.decoder.fused
        return None if self.format is None else self.format == THESIS_LINES

    def stats(self) -> dict[str, int]:
        d = self.decoder
        counters = {"undetected_bytes_dropped": self.undetected_bytes_dropped,
                    "format_switches": self.format_switches}
        if d is None:
            return counters
        return d.stats() | counters


__all__ = ["AutoDecoder", "CsvTextDecoder", "detect_format", "parse_csv_line", "FORMATS", "PROTOCOL_V1",
           "THESIS_LINES", "CSV", "SKETCH_LINES", "FrameDecoder"]
