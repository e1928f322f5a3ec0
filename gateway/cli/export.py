"""`python -m gateway export IN -o OUT [--force]`: recording CSV v1 -> MCAP, or MCAP -> CSV v1
(the direction from the extensions). Streams both ways (an hour at 400 Hz in bounded memory), shows
a progress bar on a terminal (else one final line), writes OUT.partial and renames it at the end.

A cut-off MCAP (a recorder killed mid-run) is exported up to its last complete chunk; the final
line says how many messages were recovered and why reading stopped.
Exit status: 0 done, 1 the conversion failed (unreadable input, write error), 2 a bad argument.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Callable, TextIO

from ..outputs.mcap_reader import split_topic
from ..outputs.mcap_recording import McapBlockWriter, is_mcap_path
from ..outputs.csv_recording import HEADER, RecordingError, write_exact
from ..outputs.markers import copy_markers_into, write_markers_beside
from ..outputs.recording_columns import column_blocks
from ..read_ahead import ReadAhead
from .errors import EXIT_RUNTIME, Parser as _Parser

PROG = "python -m gateway export"
PROGRESS_EVERY_S = 0.2
ESTIMATE_BYTES = 64 * 1024  # CSV: rows are estimated from the mean line length of this much
CSV_BLOCK_BYTES = 256 * 1024  # CSV -> MCAP: bytes of CSV lines parsed and encoded a block at a time (peak RSS)


def export_parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description="Converts a recording between CSV v1 and MCAP (ROS 2 sensor_msgs/Imu "
                "on /imu, MagneticField on /mag, foxglove.FrameTransform on /tf, JSON on /imuscope); the "
                "direction follows the extensions (.csv / .mcap).")
    p.add_argument("input", metavar="IN", help="a recording: FILE.csv (CSV v1) or FILE.mcap (FILE.mcap#/TOPIC: "
                   "which sensor_msgs/msg/Imu topic, when it has several)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT",
                   help="FILE.mcap for a CSV input, FILE.csv for an MCAP input")
    p.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    return p


class Progress:
    """A one-line progress bar on a terminal, redrawn at most every PROGRESS_EVERY_S; nothing
    until `done` elsewhere (logs stay clean)."""

    def __init__(self, stream: TextIO, label: str) -> None:
        self.stream = stream
        self.label = label
        self.tty = stream.isatty()
        self._next_draw = 0.0

    def update(self, fraction: float, rows: int) -> None:
        if not self.tty:
            return
        now = time.monotonic()
        if now < self._next_draw:
            return
        self._next_draw = now + PROGRESS_EVERY_S
        fraction = min(max(fraction, 0.0), 1.0)
        filled = int(fraction * 30)
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (30 - filled)}] {fraction:4.0%} {rows:,} rows")
        self.stream.flush()

    def done(self, line: str) -> None:
        if self.tty:
            self.stream.write("\r\033[K")
        self.stream.write(line + "\n")
        self.stream.flush()


def csv_to_mcap(src: Path, dst: Path, progress: Progress) -> str:
    """Writes every row of a CSV v1 recording as MCAP messages, a block at a time; returns the
    summary line."""
    estimated_rows = _estimate_rows(src)
    blocks = column_blocks(src, block_bytes=CSV_BLOCK_BYTES)
    first = next(blocks, None)
    with McapBlockWriter(dst, source={"kind": "recording", "spec": src.name,
                                      "description": "recording CSV v1"}) as rec, ReadAhead(blocks) as rest:
        if first is not None:  # (the header is checked at the first next(), before anything is written)
            rec.write_block(first)
            for block in rest:  # (the next block parsed in a thread while this one is encoded)
                rec.write_block(block)
                progress.update(rec.rows / estimated_rows, rec.rows)
        markers = copy_markers_into(rec, src)  # the sidecar's markers onto /imuscope/markers
        count = rec.rows
    return f"{count:,} rows -> {dst.name.removesuffix('.partial')}{markers}"


def mcap_to_csv(src: Path, dst: Path, progress: Progress, topic: str | None = None) -> str:
    """Writes one CSV v1 row per IMU message (with its magnetometer reading), in log-time order, a
    block at a time; what the reader refused or where it stopped is said on the final line."""
    notes: list[str] = []
    estimated_rows = max(1.0, src.stat().st_size / 160)  # ~160 bytes of zstd MCAP per row
    with open(dst, "w", encoding="ascii", newline="") as out:
        out.write(HEADER + "\n")
        rows = 0
        with ReadAhead(column_blocks(src, topic, on_notes=notes.extend)) as blocks:
            for block in blocks:  # (the next chunks read in a thread while this block is written)
                write_exact(out, block)
                rows += len(block)
                progress.update(rows / estimated_rows, rows)
    line = f"{rows:,} rows -> {dst.name.removesuffix('.partial')}"
    if notes:
        line += "; " + "; ".join(notes)
    return line


def write_csv_arrays(path: Path, t_s, accel, gyro, mag, quat, block_rows: int = 65536) -> int:
    """Writes rows as CsvRecorder does (shortest round-trip floats, empty cells for NaN), a block of
    rows at a time (no copy of the whole recording)."""
    import numpy as np

    with open(path, "w", encoding="ascii", newline="") as out:
        out.write(HEADER + "\n")
        for lo in range(0, len(t_s), block_rows):
            hi = lo + block_rows
            write_exact(out, np.column_stack([t_s[lo:hi], accel[lo:hi], gyro[lo:hi], mag[lo:hi], quat[lo:hi]]))
    return len(t_s)


def _estimate_rows(path: Path) -> float:
    """The number of rows, from the file size and the mean length of the first lines."""
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            head = f.read(ESTIMATE_BYTES)
    except OSError:
        return 1.0
    lines = head.count(b"\n")
    return max(1.0, size / (len(head) / lines)) if lines > 1 else 1.0


def _direction(src: Path, dst: Path) -> Callable[[Path, Path, Progress], str] | str:
    """The converter for these extensions, or the reason there is none."""
    if src.suffix.lower() == ".csv" and is_mcap_path(dst):
        return csv_to_mcap
    if is_mcap_path(src) and dst.suffix.lower() == ".csv":
        return mcap_to_csv
    return "convert FILE.csv -> FILE.mcap or FILE.mcap -> FILE.csv (the extensions give the direction)"


def run_export(argv: list[str]) -> int:
    parser = export_parser()
    args = parser.parse_args(argv)
    src_text, topic = split_topic(args.input)
    src, dst = Path(src_text), args.output
    convert = _direction(src, dst)
    if isinstance(convert, str):
        parser.error(convert)
    if not src.is_file():
        parser.error(f"{src}: no such file")
    if dst.exists() and not args.force:
        parser.error(f"{dst} already exists; not overwriting it (pass --force)")
    if not dst.parent.is_dir():
        parser.error(f"{dst}: no such directory: {dst.parent}")
    if dst.resolve() == src.resolve():
        parser.error("the output would overwrite the input")
    partial = dst.with_name(dst.name + ".partial")
    progress = Progress(sys.stderr, f"{src.name} -> {dst.name}")
    started = time.monotonic()
    if partial.exists() and not args.force:
        parser.error(f"{partial} already exists (another export writing it?); not overwriting it (pass --force)")
    try:
        line = convert(src, partial, progress, topic) if convert is mcap_to_csv else convert(src, partial, progress)
        os.replace(partial, dst)
        if convert is mcap_to_csv:  # /imuscope/markers into the CSV's sidecar
            line += write_markers_beside(dst, src)
    except RecordingError as exc:
        return _fail(progress, partial, str(exc))
    except OSError as exc:
        return _fail(progress, partial, f"{exc.filename or dst}: {exc.strerror or exc}")
    except KeyboardInterrupt:
        partial.unlink(missing_ok=True)
        progress.done(f"{PROG}: interrupted; nothing written")
        return 130
    except MemoryError:
        return _fail(progress, partial, f"{src}: out of memory reading it")
    except Exception as exc:  # noqa: BLE001 - a failure no check foresaw: one line, nothing half-written left
        return _fail(progress, partial, f"{src}: cannot convert ({type(exc).__name__}: {exc})")
    progress.done(f"{PROG}: {line} in {time.monotonic() - started:.1f} s")
    return 0


def _fail(progress: Progress, partial: Path, message: str) -> int:
    partial.unlink(missing_ok=True)
    progress.done(f"{PROG}: error: {message}")
    return EXIT_RUNTIME


if __name__ == "__main__":
    sys.exit(run_export(sys.argv[1:]))
