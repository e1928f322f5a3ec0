"""Markers: named moments the operator drops into a running recording, stored with the file and
read back for its replay.

- A marker is `{"name", "t_s", "recording_s", "unix_s"}`: its name (MARKER_NAME_RULE), the sensor
  time of the last sample recorded when it was dropped (the replay's timeline and seeks use that
  clock), the recording time (s since the recording's first sample) and the wall clock (Unix s).
- MCAP: one JSON message per marker on the channel `/imuscope/markers` (schema `imuscope.Marker`),
  logged at the log time of the last sample written, so it sits among the samples in Foxglove's
  panels (Raw Messages, Log) and in `mcap cat`.
- CSV v1: a sidecar `STEM.markers.json` beside `STEM.csv` (readers of CSV v1 never open it),
  rewritten whole (a temporary file, then a rename) after each drop: a crash keeps every marker
  dropped before it. The recordings directory deletes it with its recording.
- Read back with a size limit (small_files.py) and every field checked: a hostile or broken file
  is one note, a bad entry is skipped and counted, never a traceback or a stopped replay.
"""

from __future__ import annotations

import json
import math
import os
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..small_files import read_small_text

TOPIC_MARKERS = "/imuscope/markers"
MARKER_SCHEMA_NAME = "imuscope.Marker"
SIDECAR_SUFFIX = ".markers.json"
SIDECAR_FORMAT = "imuscope-markers"
MAX_MARKERS = 1000  # in one recording (one a second for a quarter of an hour and more)
MAX_NAME_CHARS = 64
MAX_SIDECAR_BYTES = 256 * 1024  # 1000 markers of the longest name are ~150 KiB
_NAME_PUNCTUATION = " _-.,:;()#+/'!?&@="
MARKER_NAME_RULE = f"1 to {MAX_NAME_CHARS} letters, digits, spaces or {_NAME_PUNCTUATION.strip()}"
_NAME = re.compile(r"[^\W_]|[" + re.escape(_NAME_PUNCTUATION) + "]")

MARKER_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": MARKER_SCHEMA_NAME,
    "description": "imuscope: a marker the operator dropped during the recording",
    "type": "object",
    "properties": {
        "name": {"type": "string", "maxLength": MAX_NAME_CHARS},
        "t_s": {"type": "number", "description": "sensor time of the last sample before the marker, s"},
        "recording_s": {"type": "number", "description": "s since the recording's first sample"},
        "unix_s": {"type": ["number", "null"], "description": "wall clock when it was dropped, Unix s"},
    },
    "required": ["name", "t_s", "recording_s"],
}


class MarkerError(ValueError):
    """A marker name or a marker file that is not one; the message is one line."""


def checked_name(name: Any) -> str:
    """The name without the spaces around it; MarkerError with the rule for anything else."""
    if not isinstance(name, str):
        raise MarkerError(f'"name" must be text: {MARKER_NAME_RULE}')
    stripped = name.strip(" ")
    if not 1 <= len(stripped) <= MAX_NAME_CHARS or not all(_NAME.fullmatch(c) for c in stripped):
        shown = "".join(c if c.isprintable() else "?" for c in name[:40])
        raise MarkerError(f'a marker name is {MARKER_NAME_RULE} (got {shown!r}'
                          f'{"..." if len(name) > 40 else ""})')
    return stripped


@dataclass(frozen=True)
class Marker:
    name: str
    t_s: float
    recording_s: float
    unix_s: float | None = None

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "t_s": self.t_s, "recording_s": self.recording_s, "unix_s": self.unix_s}


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def marker_from_json(entry: Any) -> Marker:
    """One stored marker, checked; MarkerError says what is wrong with it."""
    if not isinstance(entry, dict):
        raise MarkerError("a marker is an object")
    name = checked_name(entry.get("name"))
    t_s, recording_s, unix_s = entry.get("t_s"), entry.get("recording_s"), entry.get("unix_s")
    if not _finite(t_s) or not _finite(recording_s) or recording_s < 0:
        raise MarkerError(f"marker {name!r}: t_s and recording_s must be finite numbers (recording_s >= 0)")
    if unix_s is not None and not _finite(unix_s):
        raise MarkerError(f"marker {name!r}: unix_s must be a number or null")
    return Marker(name, float(t_s), float(recording_s), None if unix_s is None else float(unix_s))


# -- where they are kept ----------------------------------------------------------------------

def sidecar_path(recording: Path) -> Path:
    """`STEM.markers.json` beside a CSV recording `STEM.csv`."""
    recording = Path(recording)
    return recording.with_name(recording.stem + SIDECAR_SUFFIX)


def write_sidecar(recording: Path, markers: list[Marker]) -> None:
    """The whole list, written to a temporary file first and renamed over the old one; OSError if
    it cannot be written (the recording itself goes on)."""
    path = sidecar_path(recording)
    body = json.dumps({"format": SIDECAR_FORMAT, "version": 1, "recording": Path(recording).name,
                       "markers": [m.to_json() for m in markers]}, indent=1, allow_nan=False)
    partial = path.with_name(path.name + ".partial")
    with open(partial, "w", encoding="utf-8", newline="\n") as f:
        f.write(body + "\n")
    os.replace(partial, path)


@dataclass
class ReadMarkers:
    """What a recording's markers are, in time order, and one note on what was refused (or None)."""
    markers: list[Marker]
    note: str | None = None


def _checked_entries(entries: list[Any], where: str) -> ReadMarkers:
    markers, bad, first = [], 0, None
    for entry in entries[:MAX_MARKERS]:
        try:
            markers.append(marker_from_json(entry))
        except MarkerError as exc:
            bad += 1
            first = first or str(exc)
    notes = []
    if bad:
        notes.append(f"{bad} marker(s) in {where} skipped (first: {first})")
    if len(entries) > MAX_MARKERS:
        notes.append(f"only the first {MAX_MARKERS} of {len(entries)} markers in {where} kept")
    markers.sort(key=lambda m: m.t_s)
    return ReadMarkers(markers, "; ".join(notes) or None)


def read_sidecar(recording: Path) -> ReadMarkers:
    """A CSV recording's markers from its sidecar (none if it has no sidecar)."""
    path = sidecar_path(recording)
    where = path.name
    try:
        if path.is_symlink():
            return ReadMarkers([], f"{where} ignored: a symbolic link")
        if not path.exists():
            return ReadMarkers([])
        if not path.is_file():
            return ReadMarkers([], f"{where} ignored: not a regular file")
        data = json.loads(read_small_text(path, MAX_SIDECAR_BYTES),
                          parse_constant=lambda c: (_ for _ in ()).throw(ValueError(f"{c} is not a number")))
    except OSError as exc:
        return ReadMarkers([], f"{where} ignored: {exc.strerror or exc}")
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        return ReadMarkers([], f"{where} ignored: not a markers file ({str(exc).splitlines()[0][:80]})")
    if not (isinstance(data, dict) and data.get("format") == SIDECAR_FORMAT and isinstance(data.get("markers"), list)):
        return ReadMarkers([], f'{where} ignored: not a markers file (no "format": "{SIDECAR_FORMAT}" with a list)')
    return _checked_entries(data["markers"], where)


def read_mcap_markers(path: Path) -> ReadMarkers:
    """An MCAP's markers: the JSON messages of `/imuscope/markers` (through the chunk index, so only
    the chunks that hold one are read; a file cut off, without an index, is read up to its cut by
    `_scan_markers`)."""
    from mcap.reader import make_reader

    entries: list[Any] = []
    note = None
    try:
        with open(path, "rb") as f:
            try:
                messages = make_reader(f).iter_messages(topics=[TOPIC_MARKERS], log_time_order=True)
                for _, channel, message in messages:
                    entries.append(_json_or_none(message.data, channel.message_encoding))
            except Exception:  # noqa: BLE001 - no usable summary (cut off): straight through, to the cut
                entries.clear()
                f.seek(0)
                if not _scan_markers(f, entries):
                    note = "markers read up to where the file is cut off"
    except OSError as exc:
        return ReadMarkers([], f"markers not read: {exc.strerror or exc}")
    found = _checked_entries(entries, TOPIC_MARKERS.lstrip("/"))
    found.note = "; ".join(n for n in (note, found.note) if n) or None
    return found


def _scan_markers(f, entries: list[Any]) -> bool:
    """The markers of an MCAP without a summary, to its end or its cut (False: cut). A chunk is
    opened only when the message indexes after it name a channel not seen yet or the markers'
    channel (or there are none): a recording's thousands of sample chunks are skipped unread."""
    from mcap.reader import breakup_chunk
    from mcap.records import Channel, Chunk, Message, MessageIndex
    from mcap.stream_reader import StreamReader

    topics: dict[int, str] = {}  # channel id -> topic, as the opened chunks tell
    encodings: dict[int, str] = {}
    pending: list[Any] = []  # [chunk, channel ids from its indexes]

    def take(records) -> None:
        for record in records:
            if isinstance(record, Channel):
                topics[record.id], encodings[record.id] = record.topic, record.message_encoding
            elif isinstance(record, Message) and topics.get(record.channel_id) == TOPIC_MARKERS:
                entries.append(_json_or_none(record.data, encodings[record.channel_id]))

    def settle() -> None:
        if pending:
            chunk, ids = pending
            pending.clear()
            if not ids or any(i not in topics or topics[i] == TOPIC_MARKERS for i in ids):
                take(breakup_chunk(chunk))

    try:
        for record in StreamReader(f, emit_chunks=True).records:
            if isinstance(record, MessageIndex) and pending:
                pending[1].add(record.channel_id)
                continue
            settle()
            if isinstance(record, Chunk):
                pending[:] = [record, set()]
            else:
                take([record])
    except Exception:  # noqa: BLE001 - the cut: what was read before it is kept
        settle()
        return False
    settle()
    return True


def _json_or_none(data: bytes, encoding: str) -> Any:
    if encoding != "json" or len(data) > 4096:
        return None
    try:
        return json.loads(data)
    except (UnicodeDecodeError, ValueError, RecursionError):
        return None


def marker_count(path: Path) -> int | None:
    """How many markers a finished recording holds, cheaply: a CSV's sidecar, an MCAP's summary
    (None for an MCAP without one: cut off, still written)."""
    path = Path(path)
    if path.suffix.lower() != ".mcap":
        return len(read_sidecar(path).markers)
    try:
        from mcap.reader import make_reader
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except Exception:  # noqa: BLE001 - a cut-off or foreign file: not known
        return None
    if summary is None or summary.statistics is None:
        return None
    counts = summary.statistics.channel_message_counts
    return sum(counts.get(cid, 0) for cid, c in summary.channels.items() if c.topic == TOPIC_MARKERS)


def markers_document(path: Path) -> dict[str, Any]:
    """A recording's markers as the sidecar has them (what `GET /recordings/NAME/markers` sends)."""
    found = read_markers(path)
    return {"format": SIDECAR_FORMAT, "version": 1, "recording": Path(path).name,
            "markers": [m.to_json() for m in found.markers], "note": found.note}


def read_markers(path: Path) -> ReadMarkers:
    """A recording's markers, CSV (its sidecar) or MCAP (its channel)."""
    path = Path(path)
    return read_mcap_markers(path) if path.suffix.lower() == ".mcap" else read_sidecar(path)


# -- dropping them into a running recording ---------------------------------------------------

class MarkedRecorder:
    """A recorder (CSV or MCAP, `write(raw, q, message)`, `close()`, `path`, `rows`) that takes
    markers: it notes the first and last sample's times as they pass, and `drop(name)` stores a
    marker at the last one (the sidecar of a CSV, the markers channel of an MCAP)."""

    def __init__(self, recorder) -> None:
        self.recorder = recorder
        self.markers: list[Marker] = []
        self.first_t_s: float | None = None
        self.last_t_s: float | None = None
        if getattr(recorder, "add_marker", None) is None:  # a CSV just created (or overwritten, --force):
            try:  # a sidecar of its name is an old file's, whose markers are not this recording's
                sidecar_path(self.path).unlink(missing_ok=True)
            except OSError:
                pass

    @property
    def path(self) -> Path:
        return self.recorder.path

    @property
    def rows(self) -> int:
        return self.recorder.rows

    def write(self, raw, q, message=None) -> None:
        self.recorder.write(raw, q, message)
        if self.first_t_s is None:
            self.first_t_s = raw.t_s
        self.last_t_s = raw.t_s

    def close(self) -> None:
        self.recorder.close()

    def time_problem(self, t_s: Any) -> str | None:
        """Why `t_s` is no sensor time inside the recording so far, or None."""
        first, last = self.first_t_s, self.last_t_s
        if first is not None and last is not None and _finite(t_s) and first <= t_s <= last:
            return None
        span = f"from {first:g} to {last:g} s" if first is not None and last is not None else "(none recorded yet)"
        return f'"t_s" must be a sensor time inside the recording, {span}'

    def drop(self, name: str, t_s: float | None = None, unix_s: float | None = None) -> Marker:
        """A marker at sensor time `t_s` (default: the last sample written), which must be inside the
        recording; MarkerError (one line) when it cannot be kept."""
        first, last = self.first_t_s, self.last_t_s
        if last is None or first is None:
            raise MarkerError("no sample is recorded yet: drop the marker once the samples come")
        if len(self.markers) >= MAX_MARKERS:
            raise MarkerError(f"this recording holds {MAX_MARKERS} markers already, the most it keeps")
        if t_s is None:
            t_s = last
        elif (problem := self.time_problem(t_s)) is not None:
            raise MarkerError(problem)
        marker = Marker(name, float(t_s), round(max(t_s - first, 0.0), 6),
                        round(time.time() if unix_s is None else unix_s, 3))
        add = getattr(self.recorder, "add_marker", None)
        try:
            if add is not None:  # MCAP: a message on its markers channel
                add(marker.to_json())
                self.markers.append(marker)
            else:
                write_sidecar(self.path, [*self.markers, marker])
                self.markers.append(marker)
        except OSError as exc:
            raise MarkerError(f"the marker could not be stored: {exc.strerror or exc}") from None
        return marker


def copy_markers_into(writer, src: Path) -> str:
    """`gateway export` CSV -> MCAP: the source's markers onto the writer's markers channel; the
    words for its final line ("" when there are none)."""
    found = read_markers(src)
    for marker in found.markers:
        writer.add_marker(marker.to_json())
    return _carried(found)


def write_markers_beside(csv_path: Path, src: Path) -> str:
    """`gateway export` MCAP -> CSV: the source's markers into the sidecar of the written CSV (an old
    sidecar of that name goes: it belonged to the file overwritten); the words for its final line."""
    found = read_markers(src)
    if found.markers:
        write_sidecar(csv_path, found.markers)
    else:
        sidecar_path(csv_path).unlink(missing_ok=True)
    return _carried(found)


def _carried(found: ReadMarkers) -> str:
    words = f"; {len(found.markers)} marker(s)" if found.markers else ""
    return words + (f"; {found.note}" if found.note else "")


def markable(recorder) -> MarkedRecorder | None:
    """The MarkedRecorder inside a stream's recorder (the dashboard's session wraps one), or None."""
    while recorder is not None and not isinstance(recorder, MarkedRecorder):
        recorder = getattr(recorder, "recorder", None)
    return recorder


__all__ = ["MAX_MARKERS", "MarkedRecorder", "Marker", "MarkerError", "ReadMarkers", "TOPIC_MARKERS",
           "checked_name", "markable", "read_markers", "sidecar_path", "write_sidecar"]
