"""`replay:FILE[@SPEED]`: plays a recording (CSV v1, or MCAP: `replay:FILE.mcap[#/TOPIC][@SPEED]`)
back at its recorded pace times SPEED, under control.

An MCAP is read by `gateway/outputs/mcap_reader.py`: ours, or anyone's sensor_msgs/msg/Imu topic
(TOPIC picks one of several). Our own files replay like their CSV (the filter runs on the raw
values); a foreign Imu whose orientation is set plays that orientation as a fused source, and the
operator may have its raw fields (angular velocity, acceleration, the MagneticField topic's field)
re-filtered instead and back (`set_recorded_orientation`; the dashboard's filter select, `set_filter`
with a name or null), unless they are marked unknown (`recorded_orientation()` says so in one line).
What the reader skipped is said once (`notes` in stats).

The recording is loaded once into arrays (float64: t, accel, gyro, mag, and the fused quaternion
for rows that carry only one: ~115 MB for an hour at 400 Hz), so every sample is addressable by
time. The load runs in a thread (`replay_loading.py`) and the replay plays its first rows while the
rest loads; until the whole is there the timeline's end is null and the seek controls answer
"still loading (N% read)" (a seek never lands on a row not read yet). The operator controls the playing (`pause`, `play`, `seek`, `set_speed`, `step`, `set_loop`;
`position` tells where it is); `gateway/replay_control.py` wires these to control messages and keeps
the filter's state in step with the position.

A bad row (malformed, time not finite or going backwards, or a value `sample_problem` refuses, such
as a quaternion of zeros) is skipped and counted (`rejected` in `stats()`); it never ends the
replay. A file with no usable sample in its first rows is refused at start. A pause in the
recording longer than MAX_REPLAY_GAP_S plays as MAX_REPLAY_GAP_S (the samples keep their time), so
a jump from 0 to 1e300 s cannot stall the replay.

Without a controller (`keep_open` False) the events end after the last sample, as a plain replay;
with one they wait at the end ("ended") until the operator seeks or plays again.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
from collections.abc import AsyncIterator, Callable
from pathlib import Path

import numpy as np

from ..outputs.csv_recording import RecordingError, read_recording
from ..outputs.mcap_reader import read_imu, split_topic
from ..sample import sample_problem
from .base import Source, SourceError, SourceEvent, SourceStatus, checked_file_and_speed, file_and_speed
from .replay_arrays import ReplayArrays, is_mcap, mcap_replay_arrays
from .replay_loading import ReplayLoad

log = logging.getLogger(__name__)

MAX_REPLAY_GAP_S = 5.0  # a longer pause in the recording plays as this long (recorded time)
INSPECT_SAMPLES = 50  # the rate is measured over this many first samples
INSPECT_ROWS = 1000  # a file whose first this many rows hold no usable sample is refused
MIN_SPEED, MAX_SPEED = 0.1, 10.0  # what the operator may set (the command line's SPEED is free)
PLAYING_ANNOUNCE_S = 0.25  # the timeline goes out this often while playing
IDLE_ANNOUNCE_S = 1.0  # ...and this often while paused or ended (late joiners learn it)


class PauseCompressor:
    """Maps recorded times to playing times: steps as recorded, but none longer than MAX_REPLAY_GAP_S."""

    def __init__(self) -> None:
        self._last_t_s: float | None = None
        self._paced_s = 0.0

    def __call__(self, t_s: float) -> float:
        if self._last_t_s is not None:
            self._paced_s += min(max(t_s - self._last_t_s, 0.0), MAX_REPLAY_GAP_S)
        else:
            self._paced_s = t_s
        self._last_t_s = t_s
        return self._paced_s


def load_replay_arrays(path: Path, on_reject: Callable[[str], None], topic: str | None = None,
                       on_note: Callable[[str], None] | None = None) -> ReplayArrays:
    """The recording's usable rows, loaded whole (`ReplayLoad`, waited for): each refused row told to
    `on_reject`; an MCAP: its IMU `topic` (None: the reader's pick), each note of the reader told to
    `on_note`. Raises RecordingError if it cannot be read."""
    def each(reason: str, count: int) -> None:
        for _ in range(count):
            on_reject(reason)

    load = ReplayLoad(Path(path), topic, on_reject=each, on_note=on_note or on_reject, mcap=is_mcap(Path(path)))
    load.start()
    load.wait()
    if load.error is not None:
        raise load.error
    return load.snapshot()


class ReplaySource(Source):
    kind = "replay"

    @classmethod
    def from_spec(cls, rest: str, spec: str) -> ReplaySource:
        """`replay:FILE[@SPEED]`, `replay:FILE.mcap#/TOPIC[@SPEED]`."""
        path, speed = file_and_speed(rest, spec, "replay:session.csv@2")
        path, topic = split_topic(path)
        return cls(path, speed, spec=spec, topic=topic)

    def __init__(self, path: str, speed: float = 1.0, spec: str = "", topic: str | None = None) -> None:
        self.path = checked_file_and_speed("replay", path, speed)
        self.speed = speed
        self.topic = topic
        self.spec = spec or f"replay:{path}{'#' + topic if topic else ''}@{speed:g}"
        self.rejected = 0
        self.last_rejected: str | None = None  # why, with the line (no path: viewers see it)
        self.notes: list[str] = []  # what the MCAP reader skipped or noticed, one line each
        self.wall_start_unix_s: float | None = None  # when the first sample was taken, if the file tells
        self._mcap_log_start: float | None = None
        self.imu_topics: list[str] = []
        self._recorded: bool = False  # the file carries an orientation of its own (a foreign fused MCAP)
        self._refilter_problem: str | None = None  # why its raw fields cannot be filtered instead
        self.refiltering = False  # the operator has the filter run on the raw fields instead
        self.rate_hz, self.sends_fused_quaternions = (_inspect_mcap(self) if is_mcap(self.path)
                                                      else _inspect(self.path))
        self.description = self._describe()
        self.arrays: ReplayArrays | None = None  # the whole recording, once loaded (the first events() starts it)
        self._load: ReplayLoad | None = None  # the background load (see replay_loading.py)
        self._rows: ReplayArrays | None = None  # what plays: the rows loaded so far, then `arrays`
        self._loaded_rows: ReplayArrays | None = None  # the load's snapshot `_rows` shows (refiltered or not)
        self._generation = 0  # of the load's snapshot in _rows
        self.keep_open = False  # a controller is attached: wait at the end instead of ending
        self.listeners: list[Callable[[str], None]] = []  # told "changed", "loaded", "wrapped"
        self.state = "playing"  # playing | paused | ended
        self.loop = False
        self.position_index = 0  # the next row to play
        self._emit_now: int | None = None  # a row to emit at once (seek, step), whatever the state
        self._anchor: tuple[float, float] | None = None  # (recorded t, loop time) the pace counts from
        self._changed = asyncio.Event()
        self._ended_told = False  # "ended" went out: the next sample comes with "connected" again

    def _describe(self) -> str:
        # the topic without its leading "/" (a viewer's redaction would take "/a/imu" for a path); no
        # speed: it changes while the replay runs, and the `timeline` says it (the dashboard adds it)
        topic = f" ({self.topic.lstrip('/')})" if self.topic and len(self.imu_topics) > 1 else ""
        return f"replay of {self.path.name}{topic}"

    def stats(self) -> dict:
        out = {"format": "mcap" if is_mcap(self.path) else "recording", "rejected": self.rejected,
               "last_rejected": self.last_rejected}
        if is_mcap(self.path):
            out["topic"], out["topics"], out["notes"] = self.topic, self.imu_topics, list(self.notes)
        return out

    # -- loading ------------------------------------------------------------------------------
    def load(self) -> ReplayArrays:
        """Reads the whole recording (once), waiting for it; RecordingError if it cannot be read."""
        if self.arrays is None:
            self._start_load()
            self._load.wait()
            self._take_rows()
            if self._load.error is not None:
                raise self._load.error
        return self.arrays

    def _start_load(self, on_progress: Callable[[], None] | None = None) -> None:
        if self._load is None:
            self._load = ReplayLoad(self.path, self.topic, on_reject=self._reject, on_note=self._note,
                                    mcap=is_mcap(self.path))
        self._load.start(on_progress)

    def _take_rows(self) -> None:
        """The load's latest rows become what plays; a new generation (an MCAP read whole after its
        first rows) is found by time: the replay goes on after the last row it played. Once the
        load is done, they are `arrays`."""
        load = self._load
        done = load.done  # (read before the snapshot: a done load's snapshot is its last)
        rows = load.snapshot()
        if rows is not None and rows is not self._loaded_rows:
            if self._rows is not None and load.generation != self._generation:
                self.position_index = self._index_after(rows, self.position_index)  # (no seek while loading)
            self._loaded_rows, self._generation = rows, load.generation
            self._rows = rows.refiltered() if self.refiltering else rows
            if self.wall_start_unix_s is None and len(rows):
                self.wall_start_unix_s = wall_start(self.path, rows, self._mcap_log_start)
        if done and self.arrays is None and load.error is None:
            if self._rows is None:
                self._loaded_rows = self._rows = rows
            self.arrays = self._rows
            if self._recorded and self._loaded_rows is not None:  # (the whole file decides, not its first rows)
                self._refilter_problem = None if self._loaded_rows.refilterable() else NOT_REFILTERABLE

    def _index_after(self, rows: ReplayArrays, played: int) -> int:
        """The index in `rows` after the rows [0, played) of what played so far (by their time)."""
        if played <= 0 or self._rows is None or not len(self._rows):
            return 0
        t = float(self._rows.t_s[min(played, len(self._rows)) - 1])
        return int(np.searchsorted(rows.t_s, t, side="right"))

    def loading_progress(self) -> float | None:
        """How much of the recording is loaded, 0..1; None once it is."""
        if self.arrays is not None:
            return None
        return 0.0 if self._load is None else round(self._load.fraction, 3)

    # -- the recorded orientation or a filter ---------------------------------------------------
    def recorded_orientation(self) -> dict | None:
        if not self._recorded:
            return None
        return {"playing": not self.refiltering, "refilter": self._refilter_problem}

    def set_recorded_orientation(self, playing: bool) -> None:
        """The file's own orientation (True), or its raw fields through the filter (False), from the
        next row on; ValueError (one line) when the file has no orientation of its own, its raw
        fields are marked unknown, or it is still loading."""
        if not self._recorded:
            raise ValueError("this recording carries no orientation of its own: the filter runs on its raw values")
        if playing == (not self.refiltering):
            return
        if not playing and self._refilter_problem is not None:
            raise ValueError(self._refilter_problem)
        self._loaded()  # (raises while loading: the seeks' kept states need the whole recording)
        self.refiltering = not playing
        self.arrays = self._rows = self._loaded_rows.refiltered() if self.refiltering else self._loaded_rows
        self.sends_fused_quaternions = playing
        self._changed_now()

    # -- the operator's controls ----------------------------------------------------------------
    def pause(self) -> None:
        if self.state == "playing":
            self.state = "paused"
        self._changed_now()

    def play(self) -> None:
        """Plays on; at the end, plays again from the start."""
        if self.arrays is not None and self.position_index >= len(self.arrays):
            self.seek_index(0)
        self.state = "playing"
        self._anchor = None
        self._changed_now()

    def seek(self, t_s: float) -> int:
        """Goes to the first row at or after t_s (the last row if t_s is after it): the row the replay
        continues from, emitted at once, playing or not. Returns its index."""
        return self.seek_index(self.index_at(t_s))

    def seek_index(self, i: int) -> int:
        arrays = self._loaded()
        i = min(max(int(i), 0), len(arrays) - 1)
        self.position_index = i
        self._emit_now = i
        if self.state == "ended":
            self.state = "paused"
        self._anchor = None
        self._changed_now()
        return i

    def index_at(self, t_s: float) -> int:
        """The first row at or after t_s (the last row if t_s is after it)."""
        arrays = self._loaded()
        return min(int(np.searchsorted(arrays.t_s, t_s, side="left")), len(arrays) - 1)

    def set_speed(self, speed: float) -> None:
        if not MIN_SPEED <= speed <= MAX_SPEED:
            raise ValueError(f"speed must be from {MIN_SPEED:g} to {MAX_SPEED:g}, got {speed:g}")
        self.speed = speed
        self.description = self._describe()
        self._anchor = None
        self._changed_now()

    def step(self) -> int | None:
        """Pauses and emits the next row alone; None at the end (nothing left to step to)."""
        arrays = self._loaded()
        if self.state == "playing":
            self.state = "paused"
        if self.position_index >= len(arrays):
            self._changed_now()
            return None
        self._emit_now = self.position_index
        self._changed_now()
        return self.position_index

    def set_loop(self, loop: bool) -> None:
        self.loop = bool(loop)
        if self.loop and self.state == "ended":
            self.state = "playing"
        self._changed_now()

    def position(self) -> dict:
        """Where the replay is: state, the time of the row last played (s) or, right after a seek
        or step, of the row it goes to (the one the replay continues from), the range, speed, loop
        (while the recording loads: its end is not known yet, None)."""
        arrays = self._rows
        if arrays is None or not len(arrays):
            return {"state": self.state, "t_s": None, "start_s": None, "end_s": None,
                    "speed": self.speed, "loop": self.loop}
        shown = self._emit_now if self._emit_now is not None else self.position_index - 1
        shown = min(max(shown, 0), len(arrays) - 1)
        end = round(float(arrays.t_s[-1]), 6) if self.arrays is not None else None
        return {"state": self.state, "t_s": round(float(arrays.t_s[shown]), 6),
                "start_s": round(float(arrays.t_s[0]), 6), "end_s": end,
                "wall_start_unix_s": self.wall_start_unix_s, "speed": self.speed, "loop": self.loop}

    def _loaded(self) -> ReplayArrays:
        if self.arrays is None:
            progress = self.loading_progress() or 0.0
            raise ValueError(f"the replay is still loading its recording ({progress:.0%} read); try again in a moment")
        return self.arrays

    def _changed_now(self) -> None:
        self._changed.set()
        self._tell("changed")

    def _tell(self, what: str) -> None:
        for listener in list(self.listeners):
            listener(what)

    # -- playing ------------------------------------------------------------------------------
    async def events(self) -> AsyncIterator[SourceEvent]:
        yield SourceStatus("connected", self.description)
        loop = asyncio.get_running_loop()
        if self.arrays is None:  # the rows play as they load (the first block in milliseconds)
            def progressed() -> None:
                with contextlib.suppress(RuntimeError):  # the loop closed meanwhile
                    loop.call_soon_threadsafe(self._changed.set)
            self._start_load(progressed)
        last_announce = loop.time()
        told_loaded = False
        while True:
            if self.arrays is None:
                self._take_rows()
                if self._load.error is not None:
                    yield SourceStatus("ended", f"replay stopped: {self._without_path(str(self._load.error))}")
                    return
                if self.arrays is None and (self._rows is None or self.position_index >= len(self._rows)):
                    await self._wait_for_change(IDLE_ANNOUNCE_S)  # the next rows are loading
                    continue
            if not told_loaded and self.arrays is not None:
                told_loaded = True
                self._tell("loaded")  # (the controller starts its pass over the whole recording)
            arrays = self._rows
            if self._ended_told and (self._emit_now is not None or self.state == "playing"):
                self._ended_told = False
                yield SourceStatus("connected", self.description)
            if self._emit_now is not None:
                i, self._emit_now = self._emit_now, None
                self.position_index = i + 1
                self._anchor = None
                yield arrays.sample(i)
                self._tell("changed")
                continue
            if self.state != "playing":
                if not await self._wait_for_change(IDLE_ANNOUNCE_S):
                    self._tell("changed")
                continue
            if self.position_index >= len(arrays):
                if self.loop and len(arrays):
                    self._tell("wrapped")  # the controller rewinds the filters with the position
                    if self.position_index >= len(arrays):
                        self.seek_index(0)
                    self.state = "playing"
                    continue
                self.state = "ended"
                self._tell("changed")
                self._ended_told = True
                yield SourceStatus("ended", f"end of {self.path.name}")
                if not self.keep_open:
                    return
                continue
            delay = self._delay_of(self.position_index, loop.time())
            if delay > 0:
                await self._wait_for_change(min(delay, PLAYING_ANNOUNCE_S))
                continue
            i = self.position_index
            self.position_index = i + 1
            self._compress_gap_after(i)
            yield arrays.sample(i)
            if loop.time() - last_announce >= PLAYING_ANNOUNCE_S:
                last_announce = loop.time()
                self._tell("changed")

    def _delay_of(self, i: int, now: float) -> float:
        """Seconds until row i is due at the current speed (the pace counts from the last change)."""
        t = float(self._rows.t_s[i])
        if self._anchor is None:
            self._anchor = (t, now)
        t0, wall0 = self._anchor
        return wall0 + (t - t0) / self.speed - now

    def _compress_gap_after(self, i: int) -> None:
        """A pause longer than MAX_REPLAY_GAP_S after row i plays as MAX_REPLAY_GAP_S."""
        t = self._rows.t_s
        if self._anchor is not None and i + 1 < len(t) and t[i + 1] - t[i] > MAX_REPLAY_GAP_S:
            t0, wall0 = self._anchor
            self._anchor = (t0 + float(t[i + 1] - t[i]) - MAX_REPLAY_GAP_S, wall0)

    async def _wait_for_change(self, timeout_s: float) -> bool:
        """True when a control changed something, False after timeout_s."""
        try:
            await asyncio.wait_for(self._changed.wait(), timeout_s)
        except TimeoutError:
            return False
        self._changed.clear()
        return True

    def _note(self, note: str) -> None:
        note = self._without_path(note)[:300]
        if note not in self.notes:
            self.notes.append(note)
            log.warning("%s: %s", self.path.name, note)

    def _reject(self, reason: str, count: int = 1) -> None:
        if not self.rejected:
            log.warning("%s: rows skipped (one: %s); how many is in the link stats", self.path.name,
                        self._without_path(reason)[:200])
        self.rejected += count
        self.last_rejected = self._without_path(reason)[:200]

    def close(self) -> None:
        """The background load, if one runs, stops at its next block."""
        if self._load is not None:
            self._load.cancel()

    def _without_path(self, text: str) -> str:
        return text.replace(f"{self.path}:", "line ").replace(str(self.path), self.path.name)


NOT_REFILTERABLE = ("its angular velocity or linear acceleration is marked unknown (covariance[0] = -1): "
                    "the recorded orientation is all it has, it cannot be re-filtered")


def _plausible_wall_clock(t: float | None) -> float | None:
    """t if it reads as a Unix time of this century up to tomorrow, else None."""
    import time
    return round(float(t), 3) if t is not None and 946_684_800 <= t <= time.time() + 86_400 else None


def wall_start(path: Path, arrays: ReplayArrays, mcap_log_start: float | None) -> float | None:
    """When the recording's first sample was taken (Unix s), where the file tells: an MCAP's first
    log time (the gateway's or the robot's clock), sensor times that are Unix times, or the
    dashboard's file name (YYYYmmdd-HHMMSS-...)."""
    for candidate in (mcap_log_start, float(arrays.t_s[0]) if len(arrays) else None):
        found = _plausible_wall_clock(candidate)
        if found is not None:
            return found
    from ..outputs.recordings_dir import _start_of
    return _plausible_wall_clock(_start_of(path.name))


def _inspect_mcap(source: ReplaySource) -> tuple[float | None, bool]:
    """An MCAP's first rows: rate and format, the IMU topics; refused at start if unreadable."""
    try:
        imu = read_imu(source.path, source.topic, max_rows=INSPECT_SAMPLES)
    except RecordingError as exc:
        raise SourceError(f"replay: {exc}") from None
    source.topic, source.imu_topics = imu.topic, imu.imu_topics
    source._mcap_log_start = imu.log_start_s
    for note in imu.notes:
        if note.startswith("IMU topics"):  # the others are said once the whole file is read
            source._note(note)
    arrays = mcap_replay_arrays(imu)
    if not len(arrays):
        raise SourceError(f"replay: {source.path}: no usable sample in {imu.topic}"
                          + (f" ({imu.summary()})" if imu.notes else ""))
    t = arrays.t_s
    rate = (len(t) - 1) / (t[-1] - t[0]) if len(t) >= 2 and t[-1] > t[0] else None
    fused = bool(arrays.quat is not None and not np.isnan(arrays.quat[0, 0]))
    source._recorded = arrays.quat is not None and not imu.ours
    if source._recorded and not arrays.refilterable():
        source._refilter_problem = NOT_REFILTERABLE
    return rate, fused


def _inspect(path: Path) -> tuple[float | None, bool]:
    """From the first usable rows: the sample rate (None if the time stamps do not tell), and whether
    the rows carry fused quaternions only. A file that is no recording fails here, at start."""
    times, fused, bad = [], False, []
    try:
        for sample, _ in read_recording(path, on_bad_row=bad.append):
            if sample_problem(sample) is not None:
                bad.append(sample)
            else:
                times.append(sample.t_s)
                fused = not sample.has_raw
            if len(times) >= INSPECT_SAMPLES or len(bad) >= INSPECT_ROWS:
                break
    except RecordingError as exc:
        raise SourceError(str(exc)) from None
    if not times:
        first = next((str(b) for b in bad if isinstance(b, RecordingError)), "")
        raise SourceError(f"replay: {path} holds no usable sample" + (f" (first problem: {first})" if first else ""))
    if len(times) < 2 or times[-1] <= times[0]:
        return None, fused
    return (len(times) - 1) / (times[-1] - times[0]), fused
