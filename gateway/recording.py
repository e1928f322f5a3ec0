"""Recording CSV v1: write what a source produced, read it back.

Header `t,ax,ay,az,gx,gy,gz,mx,my,mz`, optionally followed by `qw,qx,qy,qz`.
Units: t in s (sensor time), a in m/s^2, g in rad/s, m in uT; empty mag cells mean no magnetometer
reading; empty a/g cells (with q filled) mean a source that sends fused quaternions only.
Values are written with Python's shortest round-trip repr, so a replay gets the exact floats back.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from .sample import ImuSample, Quaternion

SENSOR_COLUMNS = ("t", "ax", "ay", "az", "gx", "gy", "gz", "mx", "my", "mz")
QUAT_COLUMNS = ("qw", "qx", "qy", "qz")
HEADER = ",".join(SENSOR_COLUMNS + QUAT_COLUMNS)
FLUSH_INTERVAL_S = 1.0


class RecordingError(ValueError):
    """A recording file that cannot be read or written; the message names the file and line."""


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
            raise RecordingError(f"{self.path}: already exists; not overwriting a recording "
                                 "(choose another name, or pass --force)") from None
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot create: {exc.strerror}") from None
        self._file.write(HEADER + "\n")
        self.rows = 0

    def write(self, sample: ImuSample, q: Quaternion | None) -> None:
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
    """The recording as arrays, fast (numpy's parser) for offline work on long recordings.

    Same rules as `read_recording`: a last line cut short is skipped; anything malformed raises
    RecordingError naming the line (found by re-reading the file with the checking reader).
    """
    import io

    import numpy as np

    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise RecordingError(f"{path}: cannot open: {exc.strerror}") from None
    first_newline = data.find(b"\n")
    header = data[:first_newline if first_newline >= 0 else len(data)].decode("ascii", "replace").strip().split(",")
    width = len(header)
    if tuple(header[:10]) != SENSOR_COLUMNS or width not in (10, 14) or (width == 14 and tuple(header[10:]) != QUAT_COLUMNS):
        list(read_recording(path))  # raises with the checking reader's message
    body = data[first_newline + 1:] if first_newline >= 0 else b""
    cut = body.rfind(b"\n") + 1
    body = body[:cut]  # a last line cut short is dropped
    filled = body.replace(b"\r", b"").replace(b",,", b",nan,").replace(b",,", b",nan,").replace(b",\n", b",nan\n")
    try:
        table = np.loadtxt(io.BytesIO(filled), delimiter=",", ndmin=2) if filled.strip() else np.empty((0, width))
    except ValueError:
        table = None
    sensor_ok = table is not None and table.shape[1] == width and (
        np.isfinite(table[:, :7]).all() and (np.diff(table[:, 0]) >= 0).all())
    if not sensor_ok:
        # something the checking reader should explain (or rows that legitimately lack sensors)
        rows = list(read_recording(path))
        table = np.array([[s.t_s, *(s.accel_mps2 or (np.nan,) * 3), *(s.gyro_radps or (np.nan,) * 3),
                           *(s.mag_uT or (np.nan,) * 3), *((q or (np.nan,) * 4) if width == 14 else ())]
                          for s, q in rows], dtype=float).reshape(-1, width)
    return RecordingArrays(t_s=table[:, 0], accel_mps2=table[:, 1:4], gyro_radps=table[:, 4:7],
                           mag_uT=table[:, 7:10], quat=table[:, 10:14] if width == 14 else None)


def _parse_float(cell: str, where: str, column: str) -> float:
    try:
        value = float(cell)
    except ValueError:
        raise RecordingError(f"{where}: column {column}: not a number: {cell!r}") from None
    if not math.isfinite(value):
        raise RecordingError(f"{where}: column {column}: not finite: {cell!r}")
    return value


def _parse_vector(cells: list[str], names: tuple[str, ...], where: str):
    if all(c == "" for c in cells):
        return None
    if any(c == "" for c in cells):
        raise RecordingError(f"{where}: columns {','.join(names)} must be all filled or all empty")
    return tuple(_parse_float(c, where, n) for c, n in zip(cells, names))


def read_recording(path: str | os.PathLike) -> Iterator[tuple[ImuSample, Quaternion | None]]:
    """Yields (sample, recorded quaternion or None) per row.

    A last line cut short (no newline at the end: a recording killed mid-write) is skipped;
    any other malformed line raises RecordingError naming the file, line and column.
    """
    path = Path(path)
    try:
        f = open(path, encoding="ascii", newline="")
    except OSError as exc:
        raise RecordingError(f"{path}: cannot open: {exc.strerror}") from None
    with f:
        header = f.readline().strip().split(",")
        if tuple(header[:len(SENSOR_COLUMNS)]) != SENSOR_COLUMNS or len(header) not in (10, 14) or (
                len(header) == 14 and tuple(header[10:]) != QUAT_COLUMNS):
            raise RecordingError(f"{path}:1: not an imuscope recording (CSV v1): the header must be "
                                 f"{','.join(SENSOR_COLUMNS)}[,{','.join(QUAT_COLUMNS)}]")
        width = len(header)
        last_t = -math.inf
        for number, line in enumerate(f, start=2):
            where = f"{path}:{number}"
            if not line.endswith("\n"):
                return  # cut short by a crash: everything before it is intact
            line = line.rstrip("\r\n")
            if not line:
                continue
            cells = line.split(",")
            if len(cells) != width:
                raise RecordingError(f"{where}: expected {width} columns, got {len(cells)}")
            t = _parse_float(cells[0], where, "t")
            if t < last_t:
                raise RecordingError(f"{where}: time goes backwards ({t} s after {last_t} s)")
            last_t = t
            accel = _parse_vector(cells[1:4], SENSOR_COLUMNS[1:4], where)
            gyro = _parse_vector(cells[4:7], SENSOR_COLUMNS[4:7], where)
            mag = _parse_vector(cells[7:10], SENSOR_COLUMNS[7:10], where)
            q = _parse_vector(cells[10:14], QUAT_COLUMNS, where) if width == 14 else None
            if (accel is None) != (gyro is None):
                raise RecordingError(f"{where}: accelerometer and gyro must both be present or both empty")
            if accel is None and q is None:
                raise RecordingError(f"{where}: a row needs sensor values or a quaternion")
            sample = ImuSample(t_s=t, accel_mps2=accel, gyro_radps=gyro, mag_uT=mag,
                               quat=q if accel is None else None)
            yield sample, q
