"""Recording CSV v1: write what a source produced, read it back.

Header `t,ax,ay,az,gx,gy,gz,mx,my,mz`, optionally followed by `qw,qx,qy,qz`.
Units: t in s (sensor time), a in m/s^2, g in rad/s, m in uT; empty mag cells mean no magnetometer
reading; empty a/g cells (with q filled) mean a source that sends fused quaternions only.
Values are written as their shortest round-trip text (a recorder: Python's repr; `write_exact`: pyarrow's
writer, "1" for 1.0), so a replay gets the exact floats back; a reader takes either form.
"""

from __future__ import annotations

import contextlib
import errno
import math
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from .csv_row import SENSOR_COLUMNS, CellError, parse_sensor_cells, parse_vector
from ..sample import ImuSample, Quaternion
from ..errors import ImuscopeError

if TYPE_CHECKING:
    import numpy as np

QUAT_COLUMNS = ("qw", "qx", "qy", "qz")
HEADER = ",".join(SENSOR_COLUMNS + QUAT_COLUMNS)
FLUSH_INTERVAL_S = 1.0
MAX_LINE_BYTES = 4096  # a row is ~200 bytes; a longer line is no recording (and is not read whole)
BOM = b"\xef\xbb\xbf"  # a UTF-8 byte order mark, which some editors put first: skipped


class RecordingError(ImuscopeError, ValueError):
    """A recording file that cannot be read or written; the message names the file and line."""


class RecordingExists(RecordingError):
    """The file to record to exists already (a name taken meanwhile: the caller may pick another)."""


def write_error_words(exc: OSError) -> str:
    """What a failed write says: "disk full" in plain words for a full disk or quota."""
    if exc.errno in (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC)):
        return f"disk full ({exc.strerror or 'no space left'})"
    return exc.strerror or str(exc)


def format_row(sample: ImuSample, q: Quaternion | None) -> str:
    cells = [repr(float(sample.t_s))]
    for vec in (sample.accel_mps2, sample.gyro_radps, sample.mag_uT):
        cells += ["", "", ""] if vec is None else [repr(float(v)) for v in vec]
    cells += ["", "", "", ""] if q is None else [repr(float(v)) for v in q]
    return ",".join(cells) + "\n"


class CsvRecorder:
    """Appends one line per sample. The file is line-buffered: each row reaches the OS as it is
    written, so a crash or kill loses at most a partial last line. An existing file is never
    overwritten unless `overwrite` is set."""

    def __init__(self, path: str | os.PathLike, overwrite: bool = False) -> None:
        self.path = Path(path)
        mode = "w" if overwrite else "x"
        try:
            self._file = open(self.path, mode, buffering=1, encoding="ascii", newline="")
        except FileExistsError:
            raise RecordingExists(f"{self.path}: already exists; not overwriting a recording "
                                  "(choose another name, or pass --force)") from None
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot create: {exc.strerror}") from None
        try:
            self._file.write(HEADER + "\n")
        except OSError as exc:  # a full disk: the file it made (empty, or a cut header) goes again
            with contextlib.suppress(OSError):
                self._file.close()  # (its flush fails the same way; the file is closed all the same)
            if self.path.is_file():  # (not /dev/full)
                with contextlib.suppress(OSError):
                    self.path.unlink()
            raise RecordingError(f"{self.path}: cannot write: {write_error_words(exc)}") from None
        self.rows = 0

    def write(self, sample: ImuSample, q: Quaternion | None, message: dict | None = None) -> None:
        """One row: the sample as it came, with its orientation (`message`, the wire message, is
        for recorders that keep more; a CSV row has no room for it)."""
        self._file.write(format_row(sample, q))
        self.rows += 1

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> "CsvRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class RecordingArrays:
    """A whole recording as numpy arrays (N rows): NaN marks an empty cell."""

    t_s: "np.ndarray"
    accel_mps2: "np.ndarray"
    gyro_radps: "np.ndarray"
    mag_uT: "np.ndarray"
    quat: "np.ndarray | None"  # N x 4 (w, x, y, z) if the file has q columns


def read_arrays(path: str | os.PathLike) -> RecordingArrays:
    """The recording as arrays, fast (pyarrow's or numpy's parser a block at a time, `read_table`) for offline
    work on long recordings. Same rules as `read_recording`: a last line cut short is skipped;
    anything malformed raises RecordingError naming the line."""
    path = Path(path)
    f, width = _open_past_header(path)  # (the header's width: are there q columns?)
    f.close()
    table = read_table(path)
    return RecordingArrays(t_s=table[:, 0], accel_mps2=table[:, 1:4], gyro_radps=table[:, 4:7],
                           mag_uT=table[:, 7:10], quat=table[:, 10:14] if width == 14 else None)


def _open_past_header(path: Path):
    """The recording opened and read past its header (a UTF-8 byte order mark before it skipped), and the
    header's width: 10 columns, or 14 with the quaternion. RecordingError if it cannot be opened or its
    header is not CSV v1's."""
    try:
        f = open(path, "rb")
    except OSError as exc:
        raise RecordingError(f"{path}: cannot open: {exc.strerror}") from None
    try:
        header = _short_line(f, path, 1).removeprefix(BOM).decode("ascii", "replace").strip().split(",")
        if tuple(header[:len(SENSOR_COLUMNS)]) != SENSOR_COLUMNS or len(header) not in (10, 14) or (
                len(header) == 14 and tuple(header[10:]) != QUAT_COLUMNS):
            raise RecordingError(f"{path}:1: not an imuscope recording (CSV v1): the header must be "
                                 f"{','.join(SENSOR_COLUMNS)}[,{','.join(QUAT_COLUMNS)}]")
    except BaseException:
        f.close()
        raise
    return f, len(header)


def read_recording(path: str | os.PathLike, on_bad_row: Callable[[RecordingError], None] | None = None
                   ) -> Iterator[tuple[ImuSample, Quaternion | None]]:
    """Yields (sample, recorded quaternion or None) per row.

    A last line cut short (no newline at the end: a recording killed mid-write) is skipped. A
    malformed row (not ASCII, wrong columns, not a number, time not finite or going backwards)
    raises RecordingError naming the file, line and column; with `on_bad_row`, that error is passed
    to it instead and the row skipped. A bad header, or a line longer than MAX_LINE_BYTES, always
    raises. A UTF-8 byte order mark before the header is skipped.
    """
    path = Path(path)
    f, width = _open_past_header(path)
    with f:
        last_t = -math.inf
        number = 1
        while raw := _short_line(f, path, number + 1):
            number += 1
            if not raw.endswith(b"\n"):
                return  # cut short by a crash: everything before it is intact
            try:
                sample, q = _parse_row(raw, width, f"{path}:{number}", last_t)
            except RecordingError as exc:
                if on_bad_row is None:
                    raise
                on_bad_row(exc)
                continue
            if sample is not None:
                last_t = sample.t_s
                yield sample, q


def _short_line(f, path: Path, number: int) -> bytes:
    line = f.readline(MAX_LINE_BYTES + 1)
    if len(line) > MAX_LINE_BYTES:
        raise RecordingError(f"{path}:{number}: line longer than {MAX_LINE_BYTES} bytes: not an imuscope recording")
    return line


def _parse_row(raw: bytes, width: int, where: str, last_t: float) -> tuple[ImuSample | None, Quaternion | None]:
    """One row as (sample, recorded q); (None, None) for a blank line."""
    try:
        line = raw.decode("ascii").rstrip("\r\n")
    except UnicodeDecodeError:
        raise RecordingError(f"{where}: not ASCII text (binary data?)") from None
    if not line:
        return None, None
    cells = line.split(",")
    if len(cells) != width:
        raise RecordingError(f"{where}: expected {width} columns, got {len(cells)}")
    try:
        t, accel, gyro, mag = parse_sensor_cells(cells)
        q = parse_vector(cells[10:14], QUAT_COLUMNS) if width == 14 else None
    except CellError as exc:
        raise RecordingError(f"{where}: {exc}") from None
    if (accel is None) != (gyro is None):
        raise RecordingError(f"{where}: accelerometer and gyro must both be present or both empty")
    if accel is None and q is None:
        raise RecordingError(f"{where}: a row needs sensor values or a quaternion")
    if t < last_t:
        raise RecordingError(f"{where}: time goes backwards ({t} s after {last_t} s)")
    return ImuSample(t_s=t, accel_mps2=accel, gyro_radps=gyro, mag_uT=mag, quat=q if accel is None else None), q


NEWLINE = b"\n"
BLOCK_BYTES = 1 << 20  # read_blocks: bytes of lines parsed at a time (bounds the peak of export)
EMPTY_Q_END = b",,,,\n"  # a row whose four quaternion cells are empty (the usual sensor row)


def read_blocks(path: str | os.PathLike, block_bytes: int = BLOCK_BYTES,
                on_bad_row: Callable[[RecordingError], None] | None = None) -> Iterator["np.ndarray"]:
    """The recording as blocks of rows (k x 14 float64: t, a, g, m, q; NaN for an empty cell), in
    bounded memory: pyarrow's parser (numpy's without it) on BLOCK_BYTES of whole lines at a time. Same rules as
    `read_recording` (a last line cut short is skipped; anything malformed raises RecordingError
    naming its line, found with the checking reader; with `on_bad_row` that error goes to it and
    the row is skipped), so the rows are the ones it yields."""
    import numpy as np

    for table in read_narrow_blocks(path, block_bytes, on_bad_row):
        yield table if table.shape[1] == 14 else np.column_stack([table, np.full((len(table), 14 - table.shape[1]),
                                                                                 np.nan)])


def read_narrow_blocks(path: str | os.PathLike, block_bytes: int = BLOCK_BYTES,
                       on_bad_row: Callable[[RecordingError], None] | None = None) -> Iterator["np.ndarray"]:
    """As `read_blocks`, but a block whose quaternion cells are all empty (or a file without
    them) comes as k x 10 (t, a, g, m): no column of NaN made for it."""
    path = Path(path)
    f, width = _open_past_header(path)
    with f:
        line, last_t, carry = 2, -math.inf, b""
        while True:
            chunk = f.read(block_bytes)
            data = carry + chunk if carry else chunk
            cut = data.rfind(b"\n") + 1
            if not chunk:
                cut = len(data) if data.endswith(b"\n") else cut  # a last line cut short: dropped
            body, carry = data[:cut], data[cut:]
            if len(carry) > MAX_LINE_BYTES:
                raise RecordingError(f"{path}:{line + body.count(NEWLINE)}: line longer than {MAX_LINE_BYTES} "
                                     "bytes: not an imuscope recording")
            if body:
                lines = body.count(NEWLINE)
                table = _parse_lines(body, width, path, line, last_t, lines, on_bad_row)
                if len(table):
                    last_t = float(table[-1, 0])
                    yield table
                line += lines
            if not chunk:
                return


SPLIT_LINES = 256  # a block numpy refuses is halved down to this many lines, then read row by row


def _parse_lines(body: bytes, width: int, path: Path, first_line: int, last_t: float, lines: int,
                 on_bad_row: Callable[[RecordingError], None] | None):
    """Whole lines as rows: the fast parse (`_fast_block`), or when it refuses, each half again (the
    checking reader gets only the few lines around a bad row, not the whole block)."""
    import numpy as np

    table = _fast_block(body, width, last_t, lines)
    if table is not None:
        return table
    mid = body.find(NEWLINE, len(body) // 2) + 1
    if lines <= SPLIT_LINES or not 0 < mid < len(body):
        return _checked_block(body, width, path, first_line, last_t, on_bad_row)
    head_lines = body.count(NEWLINE, 0, mid)
    head = _parse_lines(body[:mid], width, path, first_line, last_t, head_lines, on_bad_row)
    tail = _parse_lines(body[mid:], width, path, first_line + head_lines,
                        float(head[-1, 0]) if len(head) else last_t, lines - head_lines, on_bad_row)
    if not len(head) or not len(tail):
        return tail if not len(head) else head
    if head.shape[1] != tail.shape[1]:  # a block of sensor rows (10 wide) beside one with q cells
        head, tail = (np.column_stack([x, np.full((len(x), 14 - x.shape[1]), np.nan)]) for x in (head, tail))
    return np.concatenate([head, tail])


def _fast_block(body: bytes, width: int, last_t: float, lines: int):
    """A fast parse of whole lines (pyarrow's when it is installed, else numpy's), checked as the
    checking reader would; None when the checking reader must look (anything odd)."""
    # numpy and pyarrow read "nan", "inf" and "infinity" as numbers; the checking reader refuses them
    if b"n" in body or b"N" in body or b"i" in body or b"I" in body or b"\n\n" in body or body.startswith(b"\n"):
        return None
    if b"\r" in body:
        body = body.replace(b"\r", b"")
    table = _fast_parser()(body, width, lines)
    if table is None or len(table) != lines:
        return None
    return _checked_fast(table, last_t)


def _fast_parser():
    """The fast parser: `csv_arrow.parse_lines` (pyarrow's), or `_numpy_lines` without pyarrow."""
    global _FAST_PARSER
    if _FAST_PARSER is None:
        try:
            from .csv_arrow import parse_lines
        except ImportError:
            parse_lines = _numpy_lines
        _FAST_PARSER = parse_lines
    return _FAST_PARSER


_FAST_PARSER = None


def _numpy_lines(body: bytes, width: int, lines: int):
    """numpy's parse of `lines` lines of `width` cells (an empty cell: NaN) as a k x width array,
    k x 10 when every quaternion cell is empty; None if numpy refuses the text."""
    import io

    import numpy as np

    columns = None
    if width == 14 and body.count(EMPTY_Q_END) == lines and body.count(b",,") == 2 * lines and (
            body.count(b",") == 13 * lines):
        columns = range(10)  # every line is 10 numbers and four empty cells (no line is shorter)
    elif b",," in body or b",\n" in body:
        body = body.replace(b",,", b",nan,").replace(b",,", b",nan,").replace(b",\n", b",nan\n")
    try:
        table = np.loadtxt(io.BytesIO(body), delimiter=",", ndmin=2, usecols=columns)
    except ValueError:
        return None
    return table if table.shape[1] == (width if columns is None else 10) else None


def _checked_fast(table, last_t: float):
    """The parsed block if every row is one the checking reader takes (finite, in order, groups of
    cells all filled or all empty, sensor values or a quaternion), else None."""
    import numpy as np

    if not np.isfinite(table[:, 0]).all():
        return None
    t = table[:, 0]
    if t[0] < last_t or (np.diff(t) < 0).any():
        return None
    if np.isinf(table).any():  # ("nan" and "inf" were kept out; "1e999" is not: a NaN is an empty cell)
        return None
    if not np.isnan(table).any():
        return table
    a_nan, g_nan = np.isnan(table[:, 1:4]), np.isnan(table[:, 4:7])
    if (a_nan.any(axis=1) != a_nan.all(axis=1)).any() or (g_nan.any(axis=1) != g_nan.all(axis=1)).any():
        return None
    if (a_nan[:, 0] != g_nan[:, 0]).any():
        return None
    m_nan = np.isnan(table[:, 7:10])
    if (m_nan.any(axis=1) != m_nan.all(axis=1)).any():
        return None
    if table.shape[1] == 14:
        q_nan = np.isnan(table[:, 10:14])
        if (q_nan.any(axis=1) != q_nan.all(axis=1)).any() or (a_nan[:, 0] & q_nan[:, 0]).any():
            return None
    elif a_nan[:, 0].any():
        return None
    return table


def _checked_block(body: bytes, width: int, path: Path, first_line: int, last_t: float,
                   on_bad_row: Callable[[RecordingError], None] | None = None):
    """The block through the checking reader's row parser: raises naming the first bad line (with
    `on_bad_row`: tells it each bad line, skipped)."""
    import numpy as np

    rows = np.empty((body.count(NEWLINE), width))
    n = 0
    for number, raw in enumerate(body.split(NEWLINE)[:-1], start=first_line):  # (lines as readline cuts them)
        try:
            sample, q = _parse_row(raw + NEWLINE, width, f"{path}:{number}", last_t)
        except RecordingError as exc:
            if on_bad_row is None:
                raise
            on_bad_row(exc)
            continue
        if sample is None:
            continue
        last_t = sample.t_s
        rows[n, 0] = sample.t_s
        for col, vec in ((1, sample.accel_mps2), (4, sample.gyro_radps), (7, sample.mag_uT)):
            rows[n, col:col + 3] = math.nan if vec is None else vec
        if width == 14:
            rows[n, 10:14] = math.nan if q is None else q
        n += 1
    return rows[:n]


@dataclass(frozen=True)
class RecordingTable:
    """A recording as one N x 14 array (t, a, g, m, q; NaN for an empty cell) and views of it."""

    table: "np.ndarray"

    @property
    def t_s(self) -> "np.ndarray":
        return self.table[:, 0]

    @property
    def accel_mps2(self) -> "np.ndarray":
        return self.table[:, 1:4]

    @property
    def gyro_radps(self) -> "np.ndarray":
        return self.table[:, 4:7]

    @property
    def mag_uT(self) -> "np.ndarray":
        return self.table[:, 7:10]

    @property
    def quat(self) -> "np.ndarray":
        return self.table[:, 10:14]


def read_table(path: str | os.PathLike, on_bad_row: Callable[[RecordingError], None] | None = None) -> "np.ndarray":
    """The recording's rows (N x 14) from `read_narrow_blocks` straight into one array (grown by half
    when the estimate from the file size falls short): no list of rows, no copy of the whole file.
    `on_bad_row` as in `read_blocks`."""
    import numpy as np

    path = Path(path)
    try:
        capacity = max(1024, path.stat().st_size // 120)
    except OSError:
        capacity = 1024
    table = np.empty((capacity, 14))
    n = 0
    for block in read_narrow_blocks(path, on_bad_row=on_bad_row):
        if n + len(block) > len(table):
            grown = np.empty((max(n + len(block), len(table) * 3 // 2), 14))
            grown[:n] = table[:n]
            table = grown
        width = block.shape[1]
        table[n:n + len(block), :width] = block
        table[n:n + len(block), width:] = np.nan
        n += len(block)
    return table[:n]


REPEATS_PROBE = 256  # write_exact: the first values of a column looked at for repeats


def write_exact(out, table: "np.ndarray", block_rows: int = 8192) -> None:
    """Rows of floats (k x n) as CSV text to the text file `out`, each float as its shortest
    round-trip text (a reader gets the very floats back), NaN as an empty cell: through pyarrow's
    writer (`csv_arrow.write_rows`) when it is installed, else `write_repr`."""
    try:
        from .csv_arrow import write_rows
    except ImportError:
        write_repr(out, table, block_rows)
        return
    for start in range(0, len(table), block_rows):
        write_rows(out, table[start:start + block_rows])


def write_repr(out, table: "np.ndarray", block_rows: int = 8192) -> None:
    """Rows of floats as CSV text with Python's shortest round-trip repr (a reader gets the very
    floats back), NaN as an empty cell; formatted a block at a time in one `%` operation. A column
    whose values repeat (a sensor's quantized readings) has each distinct value formatted once (told
    apart by their bits, so 0.0 and -0.0 stay apart)."""
    import numpy as np

    width = table.shape[1]
    for start in range(0, len(table), block_rows):
        block = table[start:start + block_rows]
        cells = block.ravel().tolist()
        formats = []
        for j in range(width):
            column = np.ascontiguousarray(block[:, j]).view(np.int64)
            probe = column[:REPEATS_PROBE]
            if len(np.unique(probe)) * 2 > len(probe):  # mostly distinct: repr each, in the `%`
                formats.append("%r")
                continue
            distinct, which = np.unique(column, return_inverse=True)
            texts = np.array(list(map(float.__repr__, distinct.view(np.float64).tolist())), dtype=object)
            cells[j::width] = texts[which].tolist()
            formats.append("%s")
        row = ",".join(formats) + "\n"
        out.write(((row * len(block)) % tuple(cells)).replace("nan", ""))
