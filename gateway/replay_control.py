"""A replay under the operator's control: the `replay_control` message, the `timeline` broadcast,
and the filter state kept in step with the position.

    {"type":"replay_control","action":"pause"|"play"|"seek"|"speed"|"step"|"loop","t_s":..,"speed":..,"loop":..}

answered with `{"type":"ack","request":"replay_control","action":..,"from_seq":N,"timeline":{..}}` or
`{"type":"error","error":"bad-value","detail":..}`. Every viewer gets
`{"type":"timeline","state":"playing"|"paused"|"ended","t_s":..,"start_s":..,"end_s":..,"speed":..,"loop":..,
"filters_progress":..}` on every change, every PLAYING_ANNOUNCE_S while playing and every IDLE_ANNOUNCE_S
otherwise (`filters_progress`: how far the background pass is, 0..1; null when it is done).

A seek makes the orientation at the cursor the one a straight run of the filter gives there: once
a recording is loaded, a background pass runs the pipeline's filters (and the comparison) over the
whole file with their batch path, keeping a copy of their state (`OrientationFilter.copy`) every
CHECKPOINT_EVERY_ROWS rows (more apart on a file of more than MAX_CHECKPOINTS times that, so what is
kept is bounded; a filter whose state cannot be copied at a mark, Fusion between the rows where it
can be re-created, is kept at the next row where it can). A seek copies the nearest kept state
before the cursor and runs on to it; the rows of the last CONTEXT_S seconds before the cursor go to
every viewer as a `history` (a late joiner's message: the charts show the recording's window there,
not a blank one), the same rows a straight run gives. The same pass gives `replay_curves`: the
filters' Euler angles and quaternions over the whole recording, and the sensors' vectors
(CURVE_POINTS points), sent when it ends.
Switching filter or comparison (or, in a file with an orientation of its own, between it and a
filter over the raw fields) starts a new pass; when it ends the filters are put in step with the
position again, in the worker thread (`_resync`): the kept state before the cursor, then the rows
played meanwhile, until fewer than CATCH_UP_ROWS are left, which the event loop feeds before the
pipeline takes the filters over. Nothing on the event loop grows with the recording.

`ReplayControl(stream)` is a stream feature (gateway/stream_feature.py): it answers
`replay_control` for whatever `stream.source` is when a message comes, and a replay swapped in later
(`Stream.replace_source`) is controlled the same way.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import threading
import time
from typing import Any, Callable

import numpy as np

from .serve import wire
from .filters import OrientationFilter
from .filters.vqf_filter import STARTUP_STEPS as VQF_STARTUP_STEPS, VQFFilter
from .quaternion import angle_between_deg, to_euler_deg
from .sources.replay import MAX_SPEED, MIN_SPEED, ReplayArrays, ReplaySource
from .stream import HISTORY_S, HISTORY_SAMPLES
from .stream_feature import StreamFeature

CHECKPOINT_EVERY_ROWS = 1000  # rows between two kept filter states (2.5 s at 400 Hz)
MAX_CHECKPOINTS = 2000  # kept states at most (a longer file keeps them further apart)
CATCH_UP_ROWS = 50  # rows a resync leaves to the event loop (the rest runs in the worker thread)
# A filter without a compiled batch path (Fusion's update per row) is fed this many rows at a time in
# the pass, which gives up the GIL after each slice (about a millisecond): else the event loop waits
# up to the 5 ms switch interval for it after every socket call, and the stream falls behind.
PASS_SLICE_ROWS = 100
MAX_CATCH_UPS = 20  # worker-thread rounds a resync chases a playing cursor before it gives up
CURVE_POINTS = 1000  # points of the whole-recording curves (replay_curves)
# a fresh filter gets its first rows through `update`, as live (VQF sets its sample time from them)
LIVE_START_ROWS = VQF_STARTUP_STEPS + 2
ACTIONS = ("pause", "play", "seek", "speed", "step", "loop")
# after a jump, every viewer gets the recording's last CONTEXT_S before the new position (a `history`,
# at most CONTEXT_SAMPLES samples, as a late joiner's): the charts show that window, not a blank one
CONTEXT_S, CONTEXT_SAMPLES = HISTORY_S, HISTORY_SAMPLES

FilterPair = tuple[OrientationFilter, OrientationFilter | None]


# ---------------------------------------------------------------- filter state

def fresh_like(f: OrientationFilter) -> OrientationFilter:
    """A new filter of the same kind and parameters, at its start."""
    return type(f)(f.params)


def advance(f: OrientationFilter, arrays: ReplayArrays, lo: int, hi: int, calibration=None) -> np.ndarray:
    """Feeds rows [lo, hi) to the filter as the pipeline would; returns their (hi - lo) x 4
    orientations. The batch path where it gives the same (raw rows, no calibration, past the first
    LIVE_START_ROWS rows: a filter starts as the live one does, e.g. VQF takes its sample time from
    the median of its first steps), else row by row through `update`."""
    if hi <= lo:
        return np.empty((0, 4))
    if not (arrays.all_raw and calibration is None):
        return _advance_per_row(f, arrays, lo, hi, calibration)
    mid = min(max(lo, LIVE_START_ROWS), hi)
    head = _advance_per_row(f, arrays, lo, mid, None)
    if mid == hi:
        return head
    tail = np.asarray(f.run_batch(arrays.t_s[mid:hi], arrays.gyro_radps[mid:hi], arrays.accel_mps2[mid:hi],
                                  arrays.mag_uT[mid:hi]))
    return np.concatenate((head, tail)) if len(head) else tail


def _advance_per_row(f: OrientationFilter, arrays: ReplayArrays, lo: int, hi: int, calibration) -> np.ndarray:
    out = np.empty((max(hi - lo, 0), 4))
    q = f.q
    for i in range(lo, hi):
        s = arrays.sample(i)
        if calibration is not None:
            s = calibration.apply(s)
        if s.quat is None and s.has_raw:
            q = f.update(s.t_s, s.gyro_radps, s.accel_mps2, s.mag_uT)
        else:
            q = s.quat if s.quat is not None else q
        out[i - lo] = calibration.orient(q) if calibration is not None else q
    return out


class Checkpoints:
    """Kept filter states over one recording for one pair of filters (see the module docstring)."""

    def __init__(self, arrays: ReplayArrays, primary: OrientationFilter, compare: OrientationFilter | None,
                 calibration=None) -> None:
        self.arrays = arrays
        self.calibration = calibration
        self._start: FilterPair = (fresh_like(primary), None if compare is None else fresh_like(compare))
        self.names = (primary.name, None if compare is None else compare.name)
        self.kept: list[tuple[int, FilterPair]] = [(0, self._start)]  # (next row, state), appended by build
        self.every = max(CHECKPOINT_EVERY_ROWS, -(-len(arrays) // MAX_CHECKPOINTS))  # rows between marks
        self.rows_done = 0  # how far the pass is (progress)
        self.cancelled = threading.Event()
        self.done = False
        self.failure: str | None = None
        self.curves: dict[str, Any] | None = None

    @property
    def progress(self) -> float | None:
        """How far the pass is, 0..1; None once it is done (or failed)."""
        if self.done or self.failure is not None:
            return None
        return round(self.rows_done / max(len(self.arrays), 1), 3)

    def build(self) -> None:
        """The pass over the whole recording (run it in a thread): kept states and the curves. A mark
        every `every` rows; where a filter's state cannot be copied at a mark, the pass goes on row
        by row until it can (at most `every` rows more), so no two kept states are more than twice
        `every` apart."""
        arrays, n = self.arrays, len(self.arrays)
        pair = tuple(fresh_like(f) if f is not None else None for f in self._start)
        picks = np.unique(np.linspace(0, n - 1, min(CURVE_POINTS, n)).astype(int)) if n else np.empty(0, int)
        q1, q2 = np.empty((len(picks), 4)), np.empty((len(picks), 4)) if pair[1] is not None else None

        per_row = any(f is not None and type(f).run_batch is OrientationFilter.run_batch for f in pair)
        step = PASS_SLICE_ROWS if per_row else self.every  # (a compiled batch path: its whole chunk)

        def run(lo: int, hi: int) -> None:
            for a in range(lo, hi, step):  # slices, the GIL given up after each (see PASS_SLICE_ROWS)
                b = min(a + step, hi)
                out1, out2 = self.advance_pair(pair, a, b)
                here = (picks >= a) & (picks < b)
                q1[here] = out1[picks[here] - a]
                if out2 is not None:
                    q2[here] = out2[picks[here] - a]
                self.rows_done = b
                time.sleep(0)

        lo = 0
        while lo < n:
            if self.cancelled.is_set():
                return
            hi = min(lo + self.every, n)
            run(lo, hi)
            kept = _copies(pair)
            while kept is None and hi < n and hi - lo < 2 * self.every:
                run(hi, hi + 1)
                hi += 1
                kept = _copies(pair)
            if kept is not None and hi < n:
                self.kept.append((hi, kept))
            lo = hi
        self.curves = _curves(arrays, picks, q1, q2, self.calibration)
        self.done = True

    def context_before(self, k: int, seconds: float) -> tuple[FilterPair, int, np.ndarray, np.ndarray | None]:
        """The filters before row k (as `filters_before`), and on the way the rows of the `seconds`
        before it: (filters, lo, orientations of rows [lo, k), the comparison's or None)."""
        t = self.arrays.t_s
        lo = int(np.searchsorted(t, t[k] - seconds, side="left")) if k > 0 else 0
        lo = min(lo, k)
        pair = self.filters_before(lo)
        out1, out2 = self.advance_pair(pair, lo, k)
        return pair, lo, out1, out2

    def advance_pair(self, pair: FilterPair, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray | None]:
        """Feeds rows [lo, hi) to both filters of a pair; their orientations."""
        primary, compare = pair
        out1 = advance(primary, self.arrays, lo, hi, self.calibration)
        out2 = advance(compare, self.arrays, lo, hi, self.calibration) if compare is not None else None
        return out1, out2

    def filters_before(self, k: int) -> FilterPair:
        """Copies of the filters in the state a straight run has after rows [0, k)."""
        kept = self.kept[:]  # (the build thread appends)
        start, pair = max((item for item in kept if item[0] <= k), key=lambda item: item[0])
        pair = _copies(pair) if start else None
        if pair is None:  # the start (a fresh pair), or a kept state that will not copy (none does)
            start, pair = 0, tuple(fresh_like(f) if f is not None else None for f in self._start)
        self.advance_pair(pair, start, k)
        return pair


def _copies(pair: FilterPair) -> FilterPair | None:
    """Copies of both filters, or None if one cannot be copied now."""
    primary, compare = pair
    p = primary.copy()
    c = None if compare is None else compare.copy()
    if p is None or (compare is not None and c is None):
        return None
    return p, c


def _curves(arrays: ReplayArrays, picks: np.ndarray, q1: np.ndarray, q2: np.ndarray | None,
            calibration=None) -> dict[str, Any]:
    """The whole recording at the picked rows: the filters' orientations (Euler angles, quaternions,
    the angle between them) and the sensors' vectors as the live charts show them (calibrated)."""
    def euler(qs):
        angles = [to_euler_deg(tuple(q)) for q in qs.tolist()]
        return {name: [round(a[i], 3) for a in angles] for i, name in enumerate(("roll", "pitch", "yaw"))}

    def quaternion(qs):
        return {name: [round(v, 6) for v in qs[:, i].tolist()] for i, name in enumerate("wxyz")}

    rows = [arrays.sample(i) for i in picks.tolist()]
    if calibration is not None:
        rows = [calibration.apply(s) for s in rows]

    def vectors(field: str, digits: int):
        def axis(v, i):  # an absent or non-finite vector: null
            return round(v[i], digits) if v is not None and math.isfinite(v[0] + v[1] + v[2]) else None
        got = [getattr(s, field) for s in rows]
        return {name: [axis(v, i) for v in got] for i, name in enumerate("xyz")}

    curves = {"t_s": [round(t, 4) for t in arrays.t_s[picks].tolist()], "euler_deg": euler(q1), "q": quaternion(q1),
              "compare_euler_deg": None, "compare_q": None, "angle_deg": None,
              "accel_mps2": vectors("accel_mps2", 4), "gyro_radps": vectors("gyro_radps", 6),
              "mag_uT": vectors("mag_uT", 3)}
    if q2 is not None:
        curves["compare_euler_deg"] = euler(q2)
        curves["compare_q"] = quaternion(q2)
        curves["angle_deg"] = [round(angle_between_deg(tuple(a), tuple(b)), 3) for a, b in zip(q1.tolist(), q2.tolist())]
    return curves


# ---------------------------------------------------------------- the control messages

class ReplayControl(StreamFeature):
    """The replay controls of one stream (gateway)."""

    name = "replay_control"

    def __init__(self, gateway) -> None:
        self.gateway = gateway
        self.checkpoints: Checkpoints | None = None
        self._key: tuple | None = None
        self._attached: set[int] = set()
        self._seek_lock = asyncio.Lock()
        self._jumps = 0  # seeks and rewinds so far: a resync computed before one is dropped
        self._resyncs: set[asyncio.Task] = set()
        self.attach(gateway.source)

    def controls(self):
        return {"replay_control": self.handle}

    def source_replaced(self, source) -> None:
        self.attach(source)  # a replay picked later waits at its end, tells its changes

    def greeting(self) -> list[dict[str, Any]]:
        """A viewer that joins a replay: where it is, and the whole recording's curves once the pass is
        done (they went out to the viewers there were then)."""
        source = self.replay()
        if source is None or source.arrays is None:
            return []
        out = [self._timeline_message(source)]
        checkpoints = self.checkpoints
        if checkpoints is not None and checkpoints.done and checkpoints.curves is not None:
            out.append(self._curves_message(checkpoints))
        return out

    # -- sources ------------------------------------------------------------------------------
    def replay(self) -> ReplaySource | None:
        source = self.gateway.source
        if isinstance(source, ReplaySource):
            self.attach(source)
            return source
        return None

    def attach(self, source) -> None:
        """Makes a replay source wait at its end and tell this controller what changes."""
        if not isinstance(source, ReplaySource) or id(source) in self._attached:
            return
        self._attached.add(id(source))
        source.keep_open = True
        source.listeners.append(lambda what: self._on_source_event(source, what))

    def _on_source_event(self, source: ReplaySource, what: str) -> None:
        if source is not self.gateway.source:
            return
        if what == "wrapped":
            self.seek_index(source, 0)
            return
        if source.arrays is not None:
            self.ensure_checkpoints(source)
        self.publish_timeline(source)

    def publish_timeline(self, source: ReplaySource) -> None:
        self.gateway.hub.publish(self._timeline_message(source))

    def _timeline_message(self, source: ReplaySource) -> dict[str, Any]:
        progress = self.checkpoints.progress if self.checkpoints is not None else None
        return wire.timeline({**source.position(), "filters_progress": progress,
                              "load_progress": source.loading_progress()})

    @staticmethod
    def _curves_message(checkpoints: Checkpoints) -> dict[str, Any]:
        primary, compare = checkpoints.names
        return wire.replay_curves(filter=primary, compare=compare, curves=checkpoints.curves)

    # -- kept states -----------------------------------------------------------------------
    def ensure_checkpoints(self, source: ReplaySource) -> Checkpoints:
        """The kept states for the pipeline's filters now; a new background pass if they changed."""
        pipeline = self.gateway.pipeline
        compare = pipeline.compare_filter
        key = (id(source), repr(pipeline.filter.describe()), None if compare is None else repr(compare.describe()),
               id(pipeline.calibration), id(source.arrays))  # (arrays: the recorded orientation or re-filtered)
        if key != self._key or self.checkpoints is None:
            if self.checkpoints is not None:
                self.checkpoints.cancelled.set()
            first = self._key is None or self._key[0] != id(source)
            self._key = key
            self.checkpoints = Checkpoints(source.arrays, pipeline.filter, compare, pipeline.calibration)
            self._start_pass(source, self.checkpoints, resync=not first)
        return self.checkpoints

    def _start_pass(self, source: ReplaySource, checkpoints: Checkpoints, resync: bool) -> None:
        """The pass in a daemon thread (a gateway that stops does not wait for it); its end is
        handled on the event loop."""
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:  # no loop (a benchmark, a test): seeks run from the start until built
            return

        def run() -> None:
            try:
                checkpoints.build()
            except Exception as exc:  # noqa: BLE001 - seeks then run from the kept states so far
                checkpoints.failure = f"{type(exc).__name__}: {exc}"
            with contextlib.suppress(RuntimeError):  # the loop closed meanwhile
                loop.call_soon_threadsafe(self._pass_done, source, checkpoints, resync)

        threading.Thread(target=run, name="replay-checkpoints", daemon=True).start()

    def _pass_done(self, source: ReplaySource, checkpoints: Checkpoints, resync: bool) -> None:
        if checkpoints is not self.checkpoints or source is not self.gateway.source or not checkpoints.done:
            return
        if self.ensure_checkpoints(source) is not checkpoints:
            return  # the filters changed during the pass: a new one runs
        if resync:  # a filter switched while replaying: put it where a straight run would be
            task = asyncio.ensure_future(self._resync(source, checkpoints))
            self._resyncs.add(task)
            task.add_done_callback(self._resyncs.discard)
        self.gateway.hub.publish(self._curves_message(checkpoints))
        self.publish_timeline(source)  # (its filters_progress: done)

    def _current(self, source: ReplaySource, checkpoints: Checkpoints, jumps: int) -> bool:
        """Nothing changed since a resync began: the same source, filters and no jump."""
        return source is self.gateway.source and checkpoints is self.checkpoints and jumps == self._jumps

    async def _resync(self, source: ReplaySource, checkpoints: Checkpoints) -> None:
        """The switched filters put where a straight run is at the cursor (see the module docstring):
        the work in the worker thread, the last few rows on the event loop. Playing, it chases the
        cursor; paused or ended, the row at the cursor is played again with them, after the context
        before it (the board and the charts show the new filter's orientations there at once)."""
        async with self._seek_lock:
            jumps = self._jumps
            playing = source.state == "playing"
            k = source.position_index if playing else max(source.position_index - 1, 0)
            if playing:
                pair, jump = await asyncio.to_thread(checkpoints.filters_before, k), None
            else:
                jump = await asyncio.to_thread(self._prepare_jump, source, checkpoints, k)
                pair = jump[0]
            for _ in range(MAX_CATCH_UPS):
                if not self._current(source, checkpoints, jumps):
                    return
                now = source.position_index if source.state == "playing" else k
                if now - k <= CATCH_UP_ROWS:
                    break
                await asyncio.to_thread(checkpoints.advance_pair, pair, k, now)
                k = now
            if not self._current(source, checkpoints, jumps):
                return
            if source.state == "playing":
                now = source.position_index
                if not 0 <= now - k <= CATCH_UP_ROWS:
                    return  # the cursor ran away (a machine too busy to catch up): the next pass's
                checkpoints.advance_pair(pair, k, now)
                self.gateway.pipeline.restore_filters(*pair)
            else:  # (paused meanwhile: the context from the kept states, a bounded run)
                self._jump(source, k, *(jump or self._prepare_jump(source, checkpoints, k)))

    def seek_index(self, source: ReplaySource, k: int) -> int:
        """Filters in the state before row k, the context before it, then row k is played (whatever
        the state)."""
        k = min(max(k, 0), len(source.arrays) - 1)
        return self._jump(source, k, *self._prepare_jump(source, self.ensure_checkpoints(source), k))

    def _prepare_jump(self, source: ReplaySource, checkpoints: Checkpoints, k: int) -> tuple[FilterPair, list]:
        """The work of a jump to row k, off the event loop: the filters before it, and the sample
        messages of the CONTEXT_S seconds before it (their seqs given in `_jump`)."""
        pair, lo, out1, out2 = checkpoints.context_before(k, CONTEXT_S)
        compared = out2 if self.gateway.pipeline.compare_filter is not None else None
        return pair, self._context(source.arrays, k, lo, out1, compared)

    def _jump(self, source: ReplaySource, k: int, pair: FilterPair, context: list[dict[str, Any]]) -> int:
        """On the event loop: the filters in the state before row k; every viewer (and a late joiner)
        gets the context as a `history` (the charts' window before the new position, with the seqs
        before the next sample's); then row k is played."""
        self._jumps += 1
        pipeline = self.gateway.pipeline
        pipeline.restore_filters(*pair)
        if context and context[0].get("q2") is not None and pipeline.compare_filter is None:
            context = [{key: v for key, v in m.items() if key not in ("q2", "angle_deg")} for m in context]
        first = pipeline.reserve_seqs(len(context))
        for i, message in enumerate(context):
            message["seq"] = first + i
        self.gateway.history.clear()
        self.gateway.history.extend(context)
        self.gateway.hub.publish_history(context)
        return source.seek_index(k)

    def _context(self, arrays: ReplayArrays, k: int, lo: int, out1: np.ndarray,
                 out2: np.ndarray | None) -> list[dict[str, Any]]:
        """The `sample` messages of rows [lo, k), every step-th row back from k - 1 (seq 0 until
        `_jump` numbers them)."""
        n = k - lo
        if n <= 0:
            return []
        step = -(-n // CONTEXT_SAMPLES)
        q1 = out1.tolist()
        q2 = None if out2 is None else out2.tolist()
        rx = time.time()
        past = self.gateway.pipeline.past_message
        return [past(0, arrays.sample(i), tuple(q1[i - lo]), None if q2 is None else tuple(q2[i - lo]), rx)
                for i in range(k - 1 - (n - 1) // step * step, k, step)]

    # -- the message ---------------------------------------------------------------------------
    def handle(self, request: dict[str, Any]) -> dict[str, Any]:
        source = self.replay()
        if source is None:
            return _error(f"this stream is no replay (its source is {self.gateway.source.kind or 'live'}): "
                          "there is no timeline to control")
        action = request.get("action")
        if action not in ACTIONS:
            return _error(f'"action" must be one of {", ".join(ACTIONS)}')
        if source.arrays is None and action in ("seek", "step"):  # (pause, play, speed, loop: while it loads too)
            return _error(f"the replay is still loading its recording ({source.loading_progress() or 0:.0%} read); "
                          "try again in a moment")
        if action == "seek":
            return self._seek_off_loop(source, request)
        problem = HANDLERS[action](self, source, request)
        if problem is not None:
            return _error(problem)
        return wire.ack("replay_control", action=action, from_seq=self.gateway.pipeline.next_seq,
                        timeline=source.position())

    def _pause(self, source: ReplaySource, request) -> str | None:
        source.pause()
        return None

    def _play(self, source: ReplaySource, request) -> str | None:
        if source.arrays is not None and source.position_index >= len(source.arrays):  # ended: from the start
            self.seek_index(source, 0)
        source.play()
        return None

    async def _seek_off_loop(self, source: ReplaySource, request) -> dict[str, Any]:
        """A seek: the filter states are computed in a thread (before the background pass is done
        that can take seconds on a long recording, and the stream must not stop meanwhile); one
        seek at a time, then the jump happens on the event loop."""
        t = request.get("t_s")
        start, end = float(source.arrays.t_s[0]), float(source.arrays.t_s[-1])
        if not _is_number(t) or not start <= t <= end:
            return _error(f'"t_s" must be a time in the recording, from {start:g} to {end:g} s')
        async with self._seek_lock:
            k = min(max(source.index_at(float(t)), 0), len(source.arrays) - 1)
            checkpoints = self.ensure_checkpoints(source)
            jump = await asyncio.to_thread(self._prepare_jump, source, checkpoints, k)
            if source is not self.gateway.source:
                return _error("the stream's source changed during the seek")
            self._jump(source, k, *jump)
        return wire.ack("replay_control", action="seek", from_seq=self.gateway.pipeline.next_seq,
                        timeline=source.position())

    def _seek(self, source: ReplaySource, request) -> str | None:
        t = request.get("t_s")
        start, end = float(source.arrays.t_s[0]), float(source.arrays.t_s[-1])
        if not _is_number(t) or not start <= t <= end:
            return f'"t_s" must be a time in the recording, from {start:g} to {end:g} s'
        self.seek_index(source, source.index_at(float(t)))
        return None

    def _speed(self, source: ReplaySource, request) -> str | None:
        speed = request.get("speed")
        if not _is_number(speed) or not MIN_SPEED <= speed <= MAX_SPEED:
            return f'"speed" must be a number from {MIN_SPEED:g} to {MAX_SPEED:g} (times the recorded pace)'
        source.set_speed(float(speed))
        return None

    def _step(self, source: ReplaySource, request) -> str | None:
        if source.step() is None:
            return "the replay is at its end: nothing to step to (play or seek first)"
        return None

    def _loop(self, source: ReplaySource, request) -> str | None:
        loop = request.get("loop")
        if not isinstance(loop, bool):
            return '"loop" must be true or false'
        source.set_loop(loop)
        return None


HANDLERS: dict[str, Callable[[ReplayControl, ReplaySource, dict], str | None]] = {
    "pause": ReplayControl._pause, "play": ReplayControl._play, "seek": ReplayControl._seek,
    "speed": ReplayControl._speed, "step": ReplayControl._step, "loop": ReplayControl._loop,
}


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _error(detail: str) -> dict[str, Any]:
    return wire.error("bad-value", detail)


__all__ = ["ReplayControl", "Checkpoints", "advance"]
