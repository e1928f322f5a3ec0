"""One named stream: its source pumped through the pipeline to the hub, its recent history and
measured rate, its control messages, and the snapshots viewers and /healthz get of it (hello,
config, stats, health), all built from the same parts. Features (recordings, replay and device
control, calibration, MQTT, Foxglove) plug in through `StreamFeature` (gateway/stream_feature.py);
`gateway/assemble.py` puts a stream together with its features. The streams of one port are kept
in a `StreamRegistry`.

The WebSocket and HTTP side (roles, connections, /healthz routing) is `serve/server.py`'s: the
server owns the streams it serves.
"""

from __future__ import annotations

import asyncio
import sys
import time
from collections import deque
from collections.abc import Iterator
from typing import Any

from . import __version__
from .device import config as device_config
from .serve import wire
from .serve.access import OPERATOR
from .filters import FILTERS, make_filter
from .serve.hub import Hub
from .calibration.live import wire_summary
from .calibration.noise_settings import summary as noise_summary
from .pipeline import Pipeline
from .serve.redact import public_source, public_text
from .sample import ImuSample, sample_problem
from .sources import Source, SourceStatus
from .sources.base import SourceFormat
from .stream_feature import Handler, StreamFeature

# every filter a viewer may choose, with its default parameters (the same for every hello)
FILTER_CATALOG = [{"name": name, "params": make_filter(name).describe()["params"]} for name in FILTERS]
HISTORY_RATE_HZ, HISTORY_S = 50.0, 10.0  # what a late joiner gets: 10 s at up to 50 samples/s
HISTORY_SAMPLES = int(HISTORY_RATE_HZ * HISTORY_S)
STATS_INTERVAL_S = 1.0
PUMP_BACKOFF_START_S, PUMP_BACKOFF_MAX_S = 0.5, 10.0  # a source that failed is restarted after this
ERROR_LOG_EVERY_S = 10.0  # one console line per failure episode
UNITS = {"t": "s", "rx": "s (unix time)", "accel_mps2": "m/s^2", "gyro_radps": "rad/s",
         "mag_uT": "uT", "euler_deg": "deg"}


def board_summary(source: Source) -> dict[str, Any] | None:
    """The board as a person knows it, for hello / config / source: `{"id": "usb-2341-0043-SERIAL",
    "name": "Arduino Uno"}` (id: what its calibration is kept under; name: the OS's, already bounded by
    the source); None for a source the OS names no board for (a simulator, a pty, a replay)."""
    name = source.board_name()
    return None if name is None else {"id": source.device_name(), "name": name}


class RateMeter:
    """The sample rate of the samples that arrived in the last `window_s` seconds, by their sensor
    time: a burst of arrivals (a link catching up, a replay at 2x) does not change the device's rate.
    Falls back to arrivals per second when sensor time does not advance (it jumped back, or the
    source stamps nothing)."""

    def __init__(self, window_s: float = 2.0) -> None:
        self.window_s = window_s
        self._samples: deque[tuple[float, float]] = deque()  # (arrival, sensor time)

    def tick(self, now: float, t_s: float) -> None:
        self._samples.append((now, t_s))
        self._forget(now)

    def _forget(self, now: float) -> None:
        while self._samples and now - self._samples[0][0] > self.window_s:
            self._samples.popleft()

    def rate_hz(self, now: float) -> float:
        self._forget(now)
        n = len(self._samples)
        if n >= 3:
            span = self._samples[-1][1] - self._samples[0][1]
            if span > 0:
                return (n - 1) / span
        return n / self.window_s


class StreamRegistry:
    """The streams one port serves, by name, in the order given (the first is the default)."""

    def __init__(self, streams: list[Stream]) -> None:
        self.streams = list(streams)
        self.by_name = {s.name: s for s in self.streams}
        for stream in self.streams:
            stream.registry = self

    def __iter__(self) -> Iterator[Stream]:
        return iter(self.streams)

    def __len__(self) -> int:
        return len(self.streams)

    def get(self, name: str) -> Stream | None:
        return self.by_name.get(name)

    @property
    def default(self) -> Stream:
        return self.streams[0]

    def names(self) -> list[str]:
        return [s.name for s in self.streams]


class Stream:
    def __init__(self, source: Source, pipeline: Pipeline, hub: Hub | None = None, name: str = "main",
                 recorder=None, noise_settings: dict | None = None) -> None:
        self.name = name  # the stream's name (?stream=NAME) when one gateway serves several devices
        self.source = source
        self.pipeline = pipeline
        pipeline.set_source_format(source.sends_fused_quaternions)  # then each SourceFormat event
        pipeline.set_source_mag_reference(source.mag_reference())
        self.hub = hub or Hub()
        self.registry = StreamRegistry([self])  # every stream on this port (serve_streams gives the port's)
        self.history: deque[dict[str, Any]] = deque(maxlen=HISTORY_SAMPLES)
        self._history_every = 1
        self.source_state = "connecting"
        self.source_detail = ""
        self.started = time.monotonic()
        self.rate = RateMeter()
        self.noise_settings = noise_settings  # the device's `noise --apply` file (calibration/noise_settings.py)
        self.recorder = recorder  # CsvRecorder (or another with write(raw, q), close(), path); set once bound
        self.recording_error: str | None = None
        self.out_of_range = 0  # samples refused at the boundary (values no sensor of this kind gives)
        self.last_out_of_range: str | None = None
        self.sample_errors = 0  # samples whose processing failed (the filter was reset)
        self.source_failures = 0  # times the source itself failed and was restarted
        self._last_error_log = -ERROR_LOG_EVERY_S
        self._pump_task: asyncio.Task | None = None
        self.features: dict[str, StreamFeature] = {}  # by name, in the order added
        self._opened: list[StreamFeature] = []
        # every control message a viewer may send, by type: the pipeline's here, then each feature's
        self.controls: dict[str, Handler] = {
            "tare": self._control_tare,
            "untare": self._control_untare,
            "set_filter": self._control_filter,
            "compare": self._control_filter,
        }

    # -- features ---------------------------------------------------------------------------
    def add_feature(self, feature: StreamFeature) -> StreamFeature:
        """Plugs a feature in: its controls join the stream's (see gateway/stream_feature.py)."""
        if not feature.name or feature.name in self.features:
            raise ValueError(f"stream {self.name}: a feature needs a name of its own, got {feature.name!r}")
        controls = feature.controls()
        taken = sorted(set(controls) & set(self.controls))
        if taken:
            raise ValueError(f"stream {self.name}: feature {feature.name!r} claims control {taken[0]!r}, "
                             "which is answered already")
        self.features[feature.name] = feature
        self.controls.update(controls)
        return feature

    def remove_feature(self, feature: StreamFeature) -> None:
        """Unplugs a feature (its controls go with it); nothing if it is not this stream's."""
        if self.features.get(feature.name) is not feature:
            return
        del self.features[feature.name]
        for kind in feature.controls():
            self.controls.pop(kind, None)
        if feature in self._opened:
            self._opened.remove(feature)

    def feature(self, name: str) -> StreamFeature | None:
        return self.features.get(name)

    def open_features(self) -> None:
        """Once the port is bound: every feature's `open()`, in the order added. A feature that
        raises ends the opening; those opened before it are closed by `close_features()`."""
        for feature in list(self.features.values()):
            feature.open()
            self._opened.append(feature)

    def close_features(self) -> None:
        """The opened features' `close()`, the last opened first."""
        while self._opened:
            self._opened.pop().close()

    # -- the pipeline's controls (the operator's): request -> ack | error ---------------------
    def _control_tare(self, request: dict[str, Any]) -> dict[str, Any]:
        return wire.ack("tare", tare_yaw_deg=round(self.pipeline.tare(), 3), from_seq=self.pipeline.next_seq)

    def _control_untare(self, request: dict[str, Any]) -> dict[str, Any]:
        self.pipeline.untare()
        return wire.ack("untare", tare_yaw_deg=0.0, from_seq=self.pipeline.next_seq)

    def _control_filter(self, request: dict[str, Any]) -> dict[str, Any]:
        """set_filter NAME / compare NAME|null; set_filter null: a replay's recorded orientation (a
        file that carries one: `Source.recorded_orientation`), a filter name there re-filters its
        raw fields."""
        kind, name = request["type"], request.get("name")
        recorded = self.source.recorded_orientation()
        if kind == "set_filter" and name is None and recorded is not None:
            return self._play_recorded(kind, True)
        if not ((isinstance(name, str) and name in FILTERS) or (kind == "compare" and name is None)):
            return wire.error("bad-value", f'"name" must be one of {", ".join(FILTERS)}'
                              + (" or null" if kind == "compare" else "")
                              + (" or null (the recording's own orientation)" if recorded is not None else ""))
        if kind == "set_filter":
            if recorded is not None and recorded["playing"]:
                problem = self._play_recorded(kind, False)
                if problem["type"] == "error":
                    return problem
            self.pipeline.set_filter(name)
        else:
            self.pipeline.set_compare(name)
        self.publish_config()
        return wire.ack(kind, name=name, from_seq=self.pipeline.next_seq)

    def _play_recorded(self, kind: str, playing: bool) -> dict[str, Any]:
        """The source's own orientation (playing) or a filter over its raw fields: an ack or an error."""
        try:
            self.source.set_recorded_orientation(playing)
        except ValueError as exc:
            return wire.error("bad-value", str(exc))
        self.pipeline.set_source_format(self.source.sends_fused_quaternions)
        self.pipeline.set_filter(self.pipeline.filter.name)  # (from the next row's tilt, as after a switch)
        self.publish_config()
        return wire.ack(kind, name=None if playing else self.pipeline.filter.name, from_seq=self.pipeline.next_seq)

    # -- the source side -------------------------------------------------------------------
    async def pump(self) -> None:
        """Feeds the source's events to the pipeline until the source ends. A source that fails
        (a bug, an input nobody foresaw) is reported as `error` and restarted with back-off: it
        never ends the gateway."""
        backoff = PUMP_BACKOFF_START_S
        while True:
            try:
                async for event in self.source.events():
                    if isinstance(event, SourceStatus):
                        self._on_status(event)
                        if event.state in ("connected", "reconnected"):
                            backoff = PUMP_BACKOFF_START_S
                    elif isinstance(event, SourceFormat):
                        # the serial format became known with the first bytes: tell viewers whether a filter runs
                        self.pipeline.set_source_format(event.fused)
                        self.publish_config()
                    else:
                        self._on_sample_guarded(event)
                return
            except Exception as exc:  # noqa: BLE001 - whatever it was, the stream goes on
                self.source_failures += 1
                self._log_error(f"source {self.source.spec}: {type(exc).__name__}: {exc}")
                self._on_status(SourceStatus("error", f"the source failed ({type(exc).__name__}); "
                                                      f"restarting in {backoff:g} s"))
            await asyncio.sleep(backoff)
            backoff = min(PUMP_BACKOFF_MAX_S, backoff * 2)

    def _log_error(self, text: str) -> None:
        now = time.monotonic()
        if now - self._last_error_log >= ERROR_LOG_EVERY_S:
            self._last_error_log = now
            print(f"imuscope: error: {public_text(text, 300)}", file=sys.stderr, flush=True)

    def _on_status(self, status: SourceStatus) -> None:
        self.source_state, self.source_detail = status.state, status.detail[:2000]
        # viewers get a bounded detail without paths; the operator sees the whole one in /healthz
        self.hub.publish(wire.status(status.state, public_text(status.detail), time.time()))
        if self.source.device_link is not None:
            self.publish_config()  # a board's status follows its INFO: viewers get its configuration

    def _on_sample_guarded(self, sample: ImuSample) -> None:
        """One sample, checked at the boundary; a failure while processing it costs that sample
        (and a filter restart), never the stream."""
        problem = sample_problem(sample)
        if problem is not None:
            self.out_of_range += 1
            self.last_out_of_range = problem
            return
        try:
            self._on_sample(sample)
        except Exception as exc:  # noqa: BLE001
            self.sample_errors += 1
            self._log_error(f"stream {self.name}: a sample failed ({type(exc).__name__}: {exc}); "
                            "the filter restarts")
            self.pipeline.set_filter(self.pipeline.filter.name)
            if self.pipeline.compare_filter is not None:
                self.pipeline.set_compare(self.pipeline.compare_filter.name)

    def link_stats(self) -> dict[str, Any]:
        """The source's link counters and the boundary's."""
        link = {**self.source.stats(), "out_of_range": self.out_of_range, "sample_errors": self.sample_errors,
                "source_failures": self.source_failures}
        for feature in self.features.values():
            link.update(feature.link_stats())  # MQTT: "broker"
        return link

    def _on_sample(self, sample: ImuSample) -> None:
        message = self.pipeline.process(sample, time.time())
        self._record(sample, message)
        self.rate.tick(time.monotonic(), sample.t_s)
        self.hub.publish_sample(message)
        if message["seq"] % self._history_every == 0:
            self.history.append(message)

    def _record(self, raw: ImuSample, message: dict[str, Any]) -> None:
        """The recording is an output beside the viewers: what came in (before calibration) with the
        orientation shown. It fails on its own (disk full...): the sample was processed once, and
        every row written so far is kept."""
        if self.recorder is None:
            return
        try:
            self.recorder.write(raw, self.pipeline.q, message)
        except OSError as exc:
            self._stop_recording(exc)

    def _stop_recording(self, exc: OSError) -> None:
        recorder, self.recorder = self.recorder, None
        self.recording_error = f"recording to {recorder.path} stopped: {exc}"
        print(f"imuscope: {self.recording_error}; the rows written so far are kept", flush=True)
        try:
            recorder.close()
        except OSError:
            pass
        reason = exc.strerror or type(exc).__name__  # viewers: what happened, not where
        self.hub.publish(wire.status(self.source_state, f"recording stopped: {reason}", time.time()))

    # -- the snapshots: hello, config, stats, health, from the same parts ---------------------
    def config(self) -> dict[str, Any]:
        """What the pipeline runs now: filter, comparison filter, calibration; the board's configuration."""
        fused = self.pipeline.source_sends_fused is True
        compare = self.pipeline.compare_filter
        return {"filter": None if fused else self.pipeline.filter.describe(),
                "compare": None if fused or compare is None else compare.describe(),
                "calibration": wire_summary(self.pipeline.calibration),
                "device": device_config.device_summary(self.source),
                "board": board_summary(self.source),
                "noise_settings": noise_summary(self.noise_settings),
                "recorded_orientation": self.source.recorded_orientation()}

    def publish_config(self) -> None:
        self.hub.publish(wire.config(self.config()))

    def streams(self) -> list[dict[str, Any]]:
        return [{"name": s.name, **s.source.describe(), "state": s.source_state} for s in self.registry]

    def hello(self, role: str = OPERATOR, shared: bool = False) -> dict[str, Any]:
        """What a viewer needs to start; a viewer (shared view) gets names, not paths."""
        source = self.source.describe()
        added = {k: v for feature in self.features.values() for k, v in feature.hello().items()}
        return {**wire.hello(
            gateway=f"imuscope {__version__}", stream=self.name,
            streams=self.streams() if role == OPERATOR else [public_source(s) for s in self.streams()],
            source=source if role == OPERATOR else public_source(source), state=self.source_state,
            config=self.config(), filters=FILTER_CATALOG, sample_rate_hz=self.source.rate_hz, units=UNITS,
            tare_yaw_deg=round(self.pipeline.tare_yaw_deg, 3), role=role, shared=shared), **added}

    def _counters(self, now: float) -> dict[str, Any]:
        """The figures stats and health share."""
        return {"samples": self.pipeline.samples, "rate_hz": self.rate.rate_hz(now), "link": self.link_stats(),
                "viewers": len(self.hub.viewers), "calibration": wire_summary(self.pipeline.calibration)}

    def stats_message(self) -> dict[str, Any]:
        c = self._counters(time.monotonic())
        fused = self.pipeline.source_sends_fused is True
        compare = self.pipeline.compare_filter
        return wire.stats(rate_hz=c["rate_hz"], samples=c["samples"], viewers=c["viewers"], link=c["link"],
                          filter_health=None if fused else self.pipeline.filter.health(),
                          compare_health=None if fused or compare is None else compare.health(),
                          calibration=c["calibration"])

    def health(self) -> dict[str, Any]:
        """/healthz for the operator: the whole state of the stream (paths included)."""
        now = time.monotonic()
        c = self._counters(now)
        health = {
            "status": "ok",
            "gateway": f"imuscope {__version__}",
            "source": {**self.source.describe(), "state": self.source_state, "detail": self.source_detail},
            "filter": self.pipeline.filter.name,
            "compare": None if self.pipeline.compare_filter is None else self.pipeline.compare_filter.name,
            "calibration": c["calibration"],
            "samples": c["samples"],
            "rate_hz": round(c["rate_hz"], 2),
            "link": c["link"],
            "last_out_of_range": self.last_out_of_range,
            "viewers": c["viewers"],
            "hub": vars(self.hub.stats),
            "mqtt": None,  # the MQTT feature's snapshot when it publishes this stream
            "noise_settings": self.noise_settings,
            "recording": None if self.recorder is None else str(self.recorder.path),
            "recording_error": self.recording_error,
            "uptime_s": round(now - self.started, 3),
            "stream": self.name,
            "streams": self.registry.names(),
        }
        for feature in self.features.values():
            health.update(feature.health())
        return health

    async def publish_stats(self) -> None:
        """Once a second: the measured rate and the link counters, for every viewer."""
        while True:
            await asyncio.sleep(STATS_INTERVAL_S)
            self.hub.publish(self.stats_message())

    async def tasks(self) -> None:
        """What keeps this stream going: the source pump, the hub's flusher, the stats."""
        if self.source.rate_hz:
            self._history_every = max(1, round(self.source.rate_hz / HISTORY_RATE_HZ))
        async with asyncio.TaskGroup() as tasks:
            tasks.create_task(self.hub.run())
            self._pump_task = tasks.create_task(self.pump())
            tasks.create_task(self.publish_stats())

    def replace_source(self, source: Source) -> None:
        """Swaps the stream's source while it runs (a recording picked for replay, back to live):
        the old one is stopped and closed, viewers get a `source` message, then the new samples."""
        for feature in list(self.features.values()):
            feature.source_replaced(source)
        old, self.source = self.source, source
        self.pipeline.set_source_format(source.sends_fused_quaternions)
        self.pipeline.set_source_mag_reference(source.mag_reference())
        if self._pump_task is not None:
            self._pump_task.cancel()
        old.close()
        self.history.clear()
        self.source_state, self.source_detail = "connecting", ""
        if source.rate_hz:
            self._history_every = max(1, round(source.rate_hz / HISTORY_RATE_HZ))
        self.pipeline.set_filter(self.pipeline.filter.name)  # a new recording starts a new orientation
        self.hub.publish(wire.source(source=public_source(source.describe()), sample_rate_hz=source.rate_hz,
                                     config=self.config()))
        self._pump_task = asyncio.get_running_loop().create_task(self.pump())
