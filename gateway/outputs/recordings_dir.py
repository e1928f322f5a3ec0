"""The recordings directory: where dashboard recordings live, their names, safe look-ups, the
listing and delete.

- The directory is `--recordings-dir`, by default `recordings` in this OS's data folder
  (gateway/user_dirs.py; on Linux `$XDG_DATA_HOME/imuscope/recordings`, else
  `~/.local/share/imuscope/recordings`); it is created when the first recording starts.
- The gateway names each file `YYYYMMDD-HHMMSS-STREAM.csv` (`.mcap` when asked; local time) and
  never overwrites one: a taken name gets `-2`, `-3`...
- A name from a client is only ever a plain name: RECORDING_NAME, directly in the directory, a
  regular file (a symlink is refused, whatever it points at), `.csv` or `.mcap`. Nothing else
  is listed, downloaded, deleted or replayed.

The controls are `recordings_control.py`, the HTTP routes `recordings_http.py`.
"""

from __future__ import annotations

import contextlib
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .csv_row import SENSOR_COLUMNS, CellError, parse_number
from .csv_recording import RecordingError, RecordingExists
from .markers import marker_count, sidecar_path
from ..portable_names import WINDOWS_DEVICE
from ..user_dirs import found_dir

FORMATS = {"csv": ".csv", "mcap": ".mcap"}
# (never a name Windows keeps for a device: NUL.csv, con.mcap...)
RECORDING_NAME = re.compile(r"(?!" + WINDOWS_DEVICE + r"\.)[A-Za-z0-9][A-Za-z0-9_.-]{0,199}\.(?:csv|mcap)")
NAME_TIME = re.compile(r"(\d{8}-\d{6})-")
TAIL_BYTES = 8192  # the last row's time is read from this many last bytes


def default_recordings_dir() -> Path:
    """`recordings` in this OS's data folder (gateway/user_dirs.py): on Linux
    `$XDG_DATA_HOME/imuscope/recordings`, else `~/.local/share/imuscope/recordings`."""
    return found_dir("data", "recordings")


def recording_name(stream: str, fmt: str, when: float, suffix_number: int = 1) -> str:
    """`YYYYMMDD-HHMMSS-STREAM.csv` (local time), with `-N` before the extension from N = 2."""
    safe = re.sub(r"[^A-Za-z0-9_-]", "_", stream)[:40] or "stream"
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(when))
    counter = "" if suffix_number == 1 else f"-{suffix_number}"
    return f"{stamp}-{safe}{counter}{FORMATS[fmt]}"


@dataclass
class _Summary:
    """What a finished CSV file says about itself, cached by (size, mtime)."""
    key: tuple[int, int]
    rows: int
    first_t: float | None
    last_t: float | None


@dataclass
class RecordingsDir:
    """The directory: new names, safe look-ups, the listing, delete."""
    root: Path
    _summaries: dict[str, _Summary] = field(default_factory=dict)

    def create_recorder(self, stream: str, fmt: str, opener, when: float | None = None):
        """A recorder on a new file (`opener(path)` creates it exclusively), named after `when`
        (default: now); the first free name."""
        self.root.mkdir(parents=True, exist_ok=True)
        when = time.time() if when is None else when
        for n in range(1, 1000):
            path = self.root / recording_name(stream, fmt, when, n)
            if path.exists() or path.is_symlink():
                continue
            try:
                return opener(path)
            except RecordingExists:  # a race with another writer: the next name (any other failure
                continue             # is the same for every name: a full disk, no permission)
        raise RecordingError(f"{self.root}: no free name for a recording of {stream!r}")

    def find(self, name: str) -> Path | None:
        """The file for a client's `name`, or None: only a plain name (RECORDING_NAME) of a regular
        file directly inside the directory; a symlink is refused even if it points inside."""
        if not isinstance(name, str) or not RECORDING_NAME.fullmatch(name):
            return None
        path = self.root / name
        try:
            if not path.is_file() or path.is_symlink():
                return None
            if path.resolve().parent != self.root.resolve():
                return None
        except OSError:
            return None
        return path

    def holds(self, path: Path) -> bool:
        """`path` is a recording's place directly inside the directory (whatever name it has)."""
        try:
            return path.resolve().parent == self.root.resolve() and RECORDING_NAME.fullmatch(path.name) is not None
        except OSError:
            return False

    def listing(self, running: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
        """Every recording, newest first: name, start (unix s), duration_s, rows, bytes, format,
        running. `running` maps the names being written to their live figures."""
        entries = []
        try:
            names = sorted(os.listdir(self.root), reverse=True)
        except FileNotFoundError:
            return []
        for name in names:
            path = self.find(name)
            if path is not None:
                entries.append(running.get(name) or self._finished_entry(name, path))
        self._summaries = {k: v for k, v in self._summaries.items() if any(e["name"] == k for e in entries)}
        return entries

    def _finished_entry(self, name: str, path: Path) -> dict[str, Any]:
        stat = path.stat()
        fmt = path.suffix[1:]
        rows = duration = None
        if fmt == "csv":
            summary = self._csv_summary(name, path, stat)
            rows = summary.rows
            if summary.first_t is not None and summary.last_t is not None:
                duration = round(max(0.0, summary.last_t - summary.first_t), 3)
            topics = None
        else:
            rows, duration, topics = _mcap_summary(path)
        entry = {"name": name, "start": _start_of(name), "duration_s": duration, "rows": rows,
                 "bytes": stat.st_size, "format": fmt, "running": False, "markers": marker_count(path)}
        if fmt == "mcap":
            entry["topics"] = topics  # its sensor_msgs/msg/Imu topics (None: no summary to tell)
        return entry

    def _csv_summary(self, name: str, path: Path, stat: os.stat_result) -> _Summary:
        key = (stat.st_size, stat.st_mtime_ns)
        cached = self._summaries.get(name)
        if cached is None or cached.key != key:
            cached = self._summaries[name] = _read_csv_summary(path, key)
        return cached

    def delete(self, name: str) -> bool:
        path = self.find(name)
        if path is None:
            return False
        path.unlink()
        self._summaries.pop(name, None)
        if path.suffix == ".csv":  # its markers (outputs/markers.py) go with it
            with contextlib.suppress(FileNotFoundError):
                sidecar_path(path).unlink()
        return True


def _start_of(name: str) -> float | None:
    """When a recording started (unix s): from the gateway's name, else None."""
    match = NAME_TIME.match(name)
    if match is None:
        return None
    try:
        return time.mktime(time.strptime(match.group(1), "%Y%m%d-%H%M%S"))
    except (ValueError, OverflowError):
        return None


def _first_cell_time(line: bytes) -> float | None:
    """The row's time (its first cell, `csv_row`), or None if it holds none."""
    try:
        return parse_number(line.split(b",", 1)[0].decode("ascii"), SENSOR_COLUMNS[0])
    except (CellError, UnicodeDecodeError):
        return None


def _read_csv_summary(path: Path, key: tuple[int, int]) -> _Summary:
    """Rows (complete lines after the header), first and last row times; a cut-off last line and
    comment lines do not count as rows' times."""
    lines = 0
    first_t = None
    with open(path, "rb") as f:
        head = f.readline()
        lines += head.endswith(b"\n")
        second = f.readline()
        if second.endswith(b"\n"):
            lines += 1
            first_t = _first_cell_time(second)
        while chunk := f.read(1 << 20):
            lines += chunk.count(b"\n")
        f.seek(max(0, key[0] - TAIL_BYTES))
        tail = f.read().split(b"\n")
    complete = [line for line in tail[:-1] if line and not line.startswith(b"#")]
    last_t = _first_cell_time(complete[-1]) if complete and lines >= 2 else None
    return _Summary(key, max(0, lines - 1), first_t, last_t)


def _mcap_summary(path: Path) -> tuple[int | None, float | None, list[str] | None]:
    """(rows, duration_s, IMU topics) from an MCAP's summary section (None each for a cut-off file).
    Rows are the messages of the topic a replay plays first (`/imu`, else the first IMU topic)."""
    from .mcap_reader import IMU_TYPES
    try:
        from mcap.reader import make_reader
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except Exception:  # noqa: BLE001 - a cut-off or foreign file: the listing says "unknown"
        return None, None, None
    if summary is None:
        return None, None, None
    topics = [c.topic for _, c in sorted(summary.channels.items())
              if getattr(summary.schemas.get(c.schema_id), "name", None) in IMU_TYPES]
    if summary.statistics is None:
        return None, None, topics
    stats = summary.statistics
    played = "/imu" if "/imu" in topics else (topics[0] if topics else None)
    imu = [cid for cid, channel in summary.channels.items() if channel.topic == played]
    rows = sum(stats.channel_message_counts.get(cid, 0) for cid in imu)
    duration = (stats.message_end_time - stats.message_start_time) / 1e9 if rows else 0.0
    return rows, round(duration, 3), topics
