"""One stream's markers: the operator's `marker` control (a named marker into the running
recording) and the `markers` broadcast of a replay (its recording's markers, for the timeline).

    {"type":"marker","name":"knee bend","t_s":12.3}   (name optional: "marker N"; t_s optional:
                                                       the last sample recorded)

t_s is the sensor time the operator pressed the key at (the dashboard sends it: typing the name
takes seconds), inside the recording.

answered with `{"type":"ack","request":"marker","name":..,"t_s":..,"recording_s":..,"count":N,
"recording":FILE}` or an error: `recording` when no recording runs (or it cannot take one more),
`bad-value` for a name that is not one (markers.py: MARKER_NAME_RULE). Viewers get `forbidden`, as
for every control.

When a replay has loaded its recording, every viewer gets `{"type":"markers","recording":NAME,
"markers":[{"name","t_s","recording_s"}..],"note":..}` (and a viewer that comes later, the same in
its hello); back to live, the same with no recording and no markers. The storage is markers.py.
"""

from __future__ import annotations

import asyncio
import contextlib
from typing import Any

import numpy as np

from ..serve import wire
from ..sources.replay import ReplaySource
from ..stream_feature import StreamFeature
from .markers import MarkerError, ReadMarkers, checked_name, markable, read_markers

SNAP_S = 1e-6  # a stored time this close to a row's time is that row's (an MCAP stamp is rounded to ns)


class MarkerControl(StreamFeature):
    name = "markers"

    def __init__(self, gateway) -> None:
        self.gateway = gateway
        self.current: dict[str, Any] | None = None  # the replay's markers message, once read
        self._attached: set[int] = set()
        self._reads: set[asyncio.Task] = set()
        self.source_replaced(gateway.source)

    def controls(self):
        return {"marker": self.handle_marker}

    def hello(self) -> dict[str, Any]:
        return {} if self.current is None else {"markers": _body(self.current)}

    # -- dropping one ------------------------------------------------------------------------
    def handle_marker(self, request: dict[str, Any]) -> dict[str, Any]:
        recorder = markable(self.gateway.recorder)
        if recorder is None:
            return wire.error("recording", "no recording is running: markers go into a recording (start one first)")
        name = request.get("name")
        t_s = request.get("t_s")
        try:
            name = f"marker {len(recorder.markers) + 1}" if name is None else checked_name(name)
        except MarkerError as exc:
            return wire.error("bad-value", str(exc))
        problem = recorder.time_problem(t_s) if t_s is not None else None
        if problem is not None:
            return wire.error("bad-value", problem)
        try:
            marker = recorder.drop(name, t_s)
        except MarkerError as exc:
            return wire.error("recording", str(exc))
        return wire.ack("marker", name=marker.name, t_s=marker.t_s, recording_s=marker.recording_s,
                        count=len(recorder.markers), recording=recorder.path.name)

    # -- a replay's markers ------------------------------------------------------------------
    def source_replaced(self, source) -> None:
        if self.current is not None:
            self.current = None
            self.gateway.hub.publish(wire.markers(recording=None, markers=[], note=None))
        if isinstance(source, ReplaySource) and id(source) not in self._attached:
            self._attached.add(id(source))
            source.listeners.append(lambda what: self._on_replay_event(source, what))
            if source.arrays is not None:
                self._on_replay_event(source, "loaded")

    def _on_replay_event(self, source: ReplaySource, what: str) -> None:
        if what != "loaded" or source is not self.gateway.source:
            return
        with contextlib.suppress(RuntimeError):  # no running loop (a test without one): nothing to send
            task = asyncio.get_running_loop().create_task(self._read(source))
            self._reads.add(task)
            task.add_done_callback(self._reads.discard)

    async def _read(self, source: ReplaySource) -> None:
        found = await asyncio.to_thread(read_markers, source.path)
        if source is not self.gateway.source or source.arrays is None:
            return
        self.current = wire.markers(recording=source.path.name, markers=replay_markers(found, source.arrays.t_s),
                                    note=found.note)
        self.gateway.hub.publish(self.current)


def replay_markers(found: ReadMarkers, t_s: np.ndarray) -> list[dict[str, Any]]:
    """The markers as the replay's timeline has them: t_s on its rows' clock (a stored time within
    SNAP_S of a row is that row's time, so a seek to it lands on that row), recording_s from its
    first row; markers outside the recording's rows are left out."""
    if not len(t_s):
        return []
    first, last = float(t_s[0]), float(t_s[-1])
    out = []
    for m in found.markers:
        t = m.t_s
        k = int(np.searchsorted(t_s, t - SNAP_S))
        if k < len(t_s) and abs(float(t_s[k]) - t) <= SNAP_S:
            t = float(t_s[k])
        if first - SNAP_S <= t <= last + SNAP_S:
            t = min(max(t, first), last)
            out.append({"name": m.name, "t_s": t, "recording_s": round(t - first, 6)})
    return out


def _body(message: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in message.items() if k != "type"}


__all__ = ["MarkerControl", "replay_markers"]
