"""One port: the dashboard at `/`, the WebSocket at `/ws`, a health check at `/healthz`.

Data flows one way: source -> pipeline (filter, tare, record) -> hub -> viewers. Viewers may send
small control messages (`tare`, `untare`); every one is validated and answered.
"""

from __future__ import annotations

import asyncio
import http
import inspect
import sys
import time
import weakref
from collections import deque
from urllib.parse import parse_qs, urlsplit
from pathlib import Path
from typing import Any, Callable

from websockets.asyncio.server import ServerConnection, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from . import __version__, replay_control, wire
from .filters import FILTERS, make_filter
from .access import OPERATOR, VIEWER, AccessPolicy, RateLimiter, token_of
from .admission import OPEN_TIMEOUT_S, Admission, Limits, connection_factory
from .redact import public_source, public_text
from . import foxglove_relay
from .http_routes import static_response
from .recordings import is_recordings_path, recordings_response
from .hub import FULL, Hub, Subscription
from .live_calibration import LiveCalibration, wire_summary
from .pipeline import Pipeline
from .sample import ImuSample, sample_problem
from .sources import Source, SourceStatus

PROTOCOL_VERSION = wire.PROTOCOL_VERSION
WEB_ROOT = Path(__file__).resolve().parent.parent / "web"
# every filter a viewer may choose, with its default parameters (the same for every hello)
FILTER_CATALOG = [{"name": name, "params": make_filter(name).describe()["params"]} for name in FILTERS]
MAX_CLIENT_MESSAGE_BYTES = 4096
CLIENT_MESSAGE_MAX_DEPTH = 8  # control messages are flat objects
CLOSE_TIMEOUT_S = 2.0  # a closing handshake that takes longer (a peer that does not read) is cut
MAX_VIEWERS = 200  # connections beyond this get 503 (--max-viewers)
CONTROL_RATE_PER_S, CONTROL_BURST = 5.0, 10.0  # client messages per connection
CONTROL_ABUSE_LIMIT = 50  # refused messages before the connection is closed (1008)
HISTORY_RATE_HZ, HISTORY_S = 50.0, 10.0  # what a late joiner gets: 10 s at up to 50 samples/s
HISTORY_SAMPLES = int(HISTORY_RATE_HZ * HISTORY_S)
STATS_INTERVAL_S = 1.0
PUMP_BACKOFF_START_S, PUMP_BACKOFF_MAX_S = 0.5, 10.0  # a source that failed is restarted after this
ERROR_LOG_EVERY_S = 10.0  # one console line per failure episode
UNITS = {"t": "s", "rx": "s (unix time)", "accel_mps2": "m/s^2", "gyro_radps": "rad/s",
         "mag_uT": "uT", "euler_deg": "deg"}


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


class Gateway:
    def __init__(self, source: Source, pipeline: Pipeline, hub: Hub | None = None,
                 web_root: Path = WEB_ROOT, calibration: LiveCalibration | None = None,
                 access: AccessPolicy | None = None, max_viewers: int = MAX_VIEWERS, name: str = "main",
                 admission: Admission | None = None, recorder=None) -> None:
        self.name = name  # the stream's name (?stream=NAME) when one gateway serves several devices
        self.peers: list[Gateway] = [self]  # every stream on this port (set by serve_streams)
        self.source = source
        self.access = access or AccessPolicy()
        self.admission = admission or Admission(Limits(max_viewers=max_viewers))  # shared by the port's streams
        self.roles: weakref.WeakKeyDictionary[ServerConnection, str] = weakref.WeakKeyDictionary()  # at handshake
        self.subscriptions: weakref.WeakKeyDictionary[ServerConnection, Subscription] = weakref.WeakKeyDictionary()
        self.history: deque[dict[str, Any]] = deque(maxlen=HISTORY_SAMPLES)
        self._history_every = 1
        self.pipeline = pipeline
        self.calibration = calibration
        if calibration is not None:
            pipeline.calibration = calibration.calibration
            pipeline.observers.append(calibration.observe)
        self.hub = hub or Hub()
        self.web_root = web_root
        self.source_state = "connecting"
        self.source_detail = ""
        self.started = time.monotonic()
        self.rate = RateMeter()
        self.mqtt = None  # the stream's MQTT publisher, if any (it sets itself here)
        self.foxglove_port: int | None = None  # the loopback Foxglove server behind /foxglove (--foxglove)
        self.recorder = recorder  # CsvRecorder (or another with write(raw, q), close(), path); set once bound
        self.recording_error: str | None = None
        self.recordings = None  # RecordingsControl: dashboard recordings (gateway/recordings.py attach)
        self._announced_fused = source.sends_fused_quaternions
        self.out_of_range = 0  # samples refused at the boundary (values no sensor of this kind gives)
        self.last_out_of_range: str | None = None
        self.sample_errors = 0  # samples whose processing failed (the filter was reset)
        self.source_failures = 0  # times the source itself failed and was restarted
        self._last_error_log = -ERROR_LOG_EVERY_S
        self.controls = self._control_table()
        self.source_listeners: list[Callable[[Source], None]] = []  # told of a source swapped in, first
        replay_control.register(self)  # replay_control messages, for a replay now or swapped in later
        self._pump_task: asyncio.Task | None = None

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
        self.hub.publish({"type": "status", "state": status.state, "detail": public_text(status.detail),
                          "rx": round(time.time(), 6)})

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
        if self.mqtt is not None:
            link["broker"] = self.mqtt.snapshot()["state"]  # connected | reconnecting | ...
        return link

    def _on_sample(self, sample: ImuSample) -> None:
        if self.source.sends_fused_quaternions != self._announced_fused:
            # the serial format became known with the first bytes: tell viewers whether a filter runs
            self._announced_fused = self.source.sends_fused_quaternions
            self._publish_config()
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
        self.hub.publish({"type": "status", "state": self.source_state, "detail": f"recording stopped: {reason}",
                          "rx": round(time.time(), 6)})

    # -- the viewer side -------------------------------------------------------------------
    def hello(self, role: str = OPERATOR) -> dict[str, Any]:
        """What a viewer needs to start; a viewer (shared view) gets names, not paths."""
        source = self.source.describe()
        return {
            "type": "hello",
            "protocol": PROTOCOL_VERSION,
            "gateway": f"imuscope {__version__}",
            "stream": self.name,
            "streams": self.streams() if role == OPERATOR else [public_source(s) for s in self.streams()],
            "source": source if role == OPERATOR else public_source(source),
            "state": self.source_state,
            **self.config(),
            "filters": FILTER_CATALOG,
            "sample_rate_hz": self.source.rate_hz,
            "frame": "ENU",
            "quaternion": "w,x,y,z; rotates sensor-frame vectors into the world frame",
            "units": UNITS,
            "tare_yaw_deg": round(self.pipeline.tare_yaw_deg, 3),
        }

    def streams(self) -> list[dict[str, Any]]:
        return [{"name": g.name, **g.source.describe(), "state": g.source_state} for g in self.peers]

    def config(self) -> dict[str, Any]:
        """What the pipeline runs now: filter, comparison filter, calibration."""
        fused = self.source.sends_fused_quaternions is True
        compare = self.pipeline.compare_filter
        return {"filter": None if fused else self.pipeline.filter.describe(),
                "compare": None if fused or compare is None else compare.describe(),
                "calibration": wire_summary(self.pipeline.calibration)}

    def _publish_config(self) -> None:
        self.hub.publish({"type": "config", **self.config()})

    async def handle_viewer(self, connection: ServerConnection) -> None:
        role = self.roles.get(connection, VIEWER)
        limiter = RateLimiter(CONTROL_RATE_PER_S, CONTROL_BURST)
        try:  # everything inside: a peer that resets at any point leaves no trace in the hub
            hello = {**self.hello(role), "role": role, "shared": self.access.share}
            await connection.send(wire.dumps(hello))
            # a late joiner's charts fill at once: the recent samples (decimated), the newest last; those
            # still waiting in the hub reach it live (it is added before the next flush)
            waiting = self.hub.pending_from_seq()
            subscription = self.subscriptions.get(connection, FULL)
            history = [subscription.shape(m) for m in self.history if waiting is None or m["seq"] < waiting]
            self.hub.add(connection, subscription, role)
            await connection.send(wire.dumps({"type": "history", "samples": history}))
            async for message in connection:
                if not limiter.allow(time.monotonic()):
                    if limiter.refused > CONTROL_ABUSE_LIMIT:
                        await connection.close(1008, "too many messages")
                        break
                    reply = _error("rate-limited", f"at most {CONTROL_RATE_PER_S:g} messages a second")
                else:
                    reply = self.handle_client_message(message, role)
                    if inspect.isawaitable(reply):  # a handler whose work runs off the event loop (a seek)
                        reply = await reply
                await connection.send(wire.dumps(reply))
        except ConnectionClosed:
            pass
        finally:
            self.hub.remove(connection)
            self.roles.pop(connection, None)

    def handle_client_message(self, message: str | bytes, role: str = OPERATOR):
        """Validates one client message and answers it (`ack` or `error`, or an awaitable of one
        from a handler whose work must not hold the event loop); never raises."""
        if isinstance(message, bytes):
            return _error("bad-message", "send JSON text messages, not binary")
        try:
            request = wire.loads(message, max_depth=CLIENT_MESSAGE_MAX_DEPTH)
        except wire.WireError as exc:
            return _error("bad-json", f"the message is not valid JSON: {exc}")
        if not isinstance(request, dict) or not isinstance(request.get("type"), str):
            return _error("bad-message", 'expected an object with a "type" string')
        kind = request["type"]
        if role != OPERATOR:
            return _error("forbidden", "this is a shared, read-only view: only the operator controls the gateway")
        handler = self.controls.get(kind)
        if handler is None:
            return _error("unknown-type", f"unknown message type {kind[:40]!r}; known: {', '.join(self.controls)}")
        return handler(request)

    # -- control messages (the operator's): type -> handler(request) -> ack | error ----------
    def _control_table(self) -> dict[str, Callable[[dict[str, Any]], dict[str, Any]]]:
        """Every control message a viewer may send, by type. A feature adds its own entries
        (`gateway.controls[type] = handler`); each handler validates its request and answers."""
        return {
            "tare": self._control_tare,
            "untare": self._control_untare,
            "set_filter": self._control_filter,
            "compare": self._control_filter,
            "calibrate": self._control_calibrate,
            "rotate_viewer_token": lambda request: self.rotate_viewer_token(),
        }

    def _control_tare(self, request: dict[str, Any]) -> dict[str, Any]:
        return {"type": "ack", "request": "tare", "tare_yaw_deg": round(self.pipeline.tare(), 3),
                "from_seq": self.pipeline.next_seq}

    def _control_untare(self, request: dict[str, Any]) -> dict[str, Any]:
        self.pipeline.untare()
        return {"type": "ack", "request": "untare", "tare_yaw_deg": 0.0, "from_seq": self.pipeline.next_seq}

    def _control_filter(self, request: dict[str, Any]) -> dict[str, Any]:
        kind, name = request["type"], request.get("name")
        if not ((isinstance(name, str) and name in FILTERS) or (kind == "compare" and name is None)):
            return _error("bad-value", f'"name" must be one of {", ".join(FILTERS)}'
                          + (" or null" if kind == "compare" else ""))
        if kind == "set_filter":
            self.pipeline.set_filter(name)
        else:
            self.pipeline.set_compare(name)
        self._publish_config()
        return {"type": "ack", "request": kind, "name": name, "from_seq": self.pipeline.next_seq}

    def _control_calibrate(self, request: dict[str, Any]) -> dict[str, Any]:
        if self.calibration is None:
            return _error("calibration", "this gateway runs without calibration")
        reply = self.calibration.handle(request)
        if reply["type"] == "ack" and request.get("action") == "save":
            self.pipeline.calibration = self.calibration.calibration
            self._publish_config()
        return reply

    # -- plain HTTP on the same port -------------------------------------------------------
    def rotate_viewer_token(self) -> dict[str, Any]:
        """A new viewer token; viewers holding the old one are disconnected (policy close)."""
        token = self.access.rotate_viewer_token()
        for gateway in self.peers:  # the token is the same for every stream
            for connection, role in list(gateway.roles.items()):
                if role == VIEWER:
                    asyncio.ensure_future(connection.close(1008, "viewer token rotated"))
        return {"type": "ack", "request": "rotate_viewer_token", "viewer_token": token}

    def process_request(self, connection: ServerConnection, request: Request) -> Response | None:
        """Every request: the Host first (DNS rebinding), then the path. /ws: Origin, token, a slot."""
        path = request.path.split("?", 1)[0]
        refused = host_refusal(self.access, request)
        if refused is not None:
            return refused
        role = self.access.role(token_of(request.path))
        if path == foxglove_relay.ROUTE and self.foxglove_port is None:
            return _response(http.HTTPStatus.NOT_FOUND, "text/plain; charset=utf-8",
                             b"no Foxglove server here: start the gateway with --foxglove PORT\n")
        if path in ("/ws", foxglove_relay.ROUTE):
            if not self.access.origin_allowed(request.headers.get("Origin"), request.headers.get("Host")):
                return _response(http.HTTPStatus.FORBIDDEN, "text/plain; charset=utf-8", b"origin not allowed\n")
            if role is None:
                return _response(http.HTTPStatus.UNAUTHORIZED, "text/plain; charset=utf-8",
                                 b"a valid token is needed: open the link the operator shared\n")
            try:
                subscription = Subscription.from_query(parse_qs(urlsplit(request.path).query))
            except ValueError as exc:
                return _response(http.HTTPStatus.BAD_REQUEST, "text/plain; charset=utf-8", f"{exc}\n".encode())
            # not shared, everyone is the desk user: one pool; shared, the operator has a reserve
            slot = OPERATOR if self.access.share and role == OPERATOR else VIEWER
            peer = connection.remote_address[0] if connection.remote_address else None
            client = self.admission.client_of(peer, request.headers.get("X-Forwarded-For"))
            refusal = self.admission.admit(connection, slot, client)
            if refusal is not None:
                return _response(http.HTTPStatus.SERVICE_UNAVAILABLE, "text/plain; charset=utf-8",
                                 f"{refusal}\n".encode())
            self.roles[connection] = role
            self.subscriptions[connection] = subscription
            return None  # continue with the WebSocket handshake
        if path == "/healthz":
            if request.method not in ("GET", "HEAD"):
                return _response(http.HTTPStatus.METHOD_NOT_ALLOWED, "text/plain; charset=utf-8",
                                 b"GET or HEAD only\n", allow="GET, HEAD")
            body = self.health() if role == OPERATOR else {"status": "ok"}
            response = _response(http.HTTPStatus.OK, "application/json", wire.dumps(body).encode())
            if request.method == "HEAD":
                response.body = b""
            return response
        if is_recordings_path(path):  # operator only; a coroutine (the file work runs in a thread)
            return recordings_response(self, request)
        return static_response(self.web_root, request.method, path, request.headers)

    def health(self) -> dict[str, Any]:
        now = time.monotonic()
        return {
            "status": "ok",
            "gateway": f"imuscope {__version__}",
            "source": {**self.source.describe(), "state": self.source_state, "detail": self.source_detail},
            "filter": self.pipeline.filter.name,
            "compare": None if self.pipeline.compare_filter is None else self.pipeline.compare_filter.name,
            "calibration": wire_summary(self.pipeline.calibration),
            "samples": self.pipeline.samples,
            "rate_hz": round(self.rate.rate_hz(now), 2),
            "link": self.link_stats(),
            "last_out_of_range": self.last_out_of_range,
            "viewers": len(self.hub.viewers),
            "hub": vars(self.hub.stats),
            "connections": self.admission.snapshot(),
            "mqtt": None if self.mqtt is None else self.mqtt.snapshot(),
            "recording": None if self.recorder is None else str(self.recorder.path),
            "recording_error": self.recording_error,
            "uptime_s": round(now - self.started, 3),
            "stream": self.name,
            "streams": [g.name for g in self.peers],
        }

    def stats_message(self) -> dict[str, Any]:
        fused = self.pipeline.fused_upstream
        return {"type": "stats", "rate_hz": round(self.rate.rate_hz(time.monotonic()), 2),
                "samples": self.pipeline.samples, "viewers": len(self.hub.viewers), "link": self.link_stats(),
                "filter_health": None if fused else self.pipeline.filter.health(),
                "calibration": wire_summary(self.pipeline.calibration)}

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
        for listener in self.source_listeners:
            listener(source)
        old, self.source = self.source, source
        if self._pump_task is not None:
            self._pump_task.cancel()
        old.close()
        self.history.clear()
        self.source_state, self.source_detail = "connecting", ""
        if source.rate_hz:
            self._history_every = max(1, round(source.rate_hz / HISTORY_RATE_HZ))
        self.pipeline.set_filter(self.pipeline.filter.name)  # a new recording starts a new orientation
        self._announced_fused = source.sends_fused_quaternions
        self.hub.publish({"type": "source", "source": public_source(source.describe()),
                          "sample_rate_hz": source.rate_hz, **self.config()})
        self._pump_task = asyncio.get_running_loop().create_task(self.pump())

    async def run(self, host: str, port: int, on_ready=None, ssl_context=None) -> None:
        await serve_streams([self], host, port, on_ready=on_ready, ssl_context=ssl_context)


async def serve_streams(gateways: list[Gateway], host: str, port: int, on_ready=None, ssl_context=None) -> None:
    """One port for one or several streams (devices): `/ws?stream=NAME` picks one (default: the
    first); the dashboard, /healthz and every other path are the same for all."""
    by_name = {g.name: g for g in gateways}
    for g in gateways:
        g.peers = gateways
    chosen: weakref.WeakKeyDictionary[ServerConnection, Gateway] = weakref.WeakKeyDictionary()

    def process_request(connection: ServerConnection, request: Request) -> Response | None:
        names = parse_qs(urlsplit(request.path).query).get("stream")
        gateway = by_name.get(names[0]) if names else gateways[0]
        if gateway is None:
            refused = host_refusal(gateways[0].access, request)
            if refused is not None:
                return refused
            # the names are the operator's to know
            known = (f"; streams: {', '.join(by_name)}"
                     if gateways[0].access.role(token_of(request.path)) == OPERATOR else "")
            return _response(http.HTTPStatus.NOT_FOUND, "text/plain; charset=utf-8",
                             f"no stream {public_text(names[0], 40)!r}{known}\n".encode())
        chosen[connection] = gateway
        return gateway.process_request(connection, request)

    async def handler(connection: ServerConnection) -> None:
        gateway = chosen[connection]
        if connection.request.path.split("?", 1)[0] == foxglove_relay.ROUTE:
            await foxglove_relay.relay(connection, gateway.foxglove_port)  # admitted like a /ws viewer
        else:
            await gateway.handle_viewer(connection)

    def select_subprotocol(connection: ServerConnection, offered) -> str | None:
        if connection.request.path.split("?", 1)[0] == foxglove_relay.ROUTE:
            return foxglove_relay.choose_subprotocol(offered)
        return None  # /ws speaks protocol v1 without a subprotocol

    admission = gateways[0].admission
    for g in gateways:
        g.admission = admission  # one port, one set of slots
    loop = asyncio.get_running_loop()
    loop.set_exception_handler(admission.exception_handler(loop.get_exception_handler()))
    async with serve(handler, host, port, process_request=process_request, compression=None,
                     max_size=MAX_CLIENT_MESSAGE_BYTES, ssl=ssl_context, close_timeout=CLOSE_TIMEOUT_S,
                     open_timeout=OPEN_TIMEOUT_S, create_connection=connection_factory(admission),
                     select_subprotocol=select_subprotocol) as server:
        if on_ready is not None:
            on_ready(server.sockets[0].getsockname()[1])
        async with asyncio.TaskGroup() as tasks:
            for g in gateways:
                tasks.create_task(g.tasks())


def host_refusal(access: AccessPolicy, request: Request) -> Response | None:
    """421 for a Host that does not name this gateway (DNS rebinding), else None."""
    host = request.headers.get("Host")
    if access.host_allowed(host):
        return None
    return _response(http.HTTPStatus.MISDIRECTED_REQUEST, "text/plain; charset=utf-8",
                     f"this gateway does not answer to the host {public_text(host or '', 60)!r}; "
                     "its operator can allow it with --allow-host NAME\n".encode())


def _error(code: str, detail: str) -> dict[str, Any]:
    return {"type": "error", "error": code, "detail": detail}


def _response(status: http.HTTPStatus, content_type: str, body: bytes, allow: str | None = None) -> Response:
    headers = Headers([("Content-Type", content_type), ("Content-Length", str(len(body))),
                       ("Cache-Control", "no-cache"), ("X-Content-Type-Options", "nosniff")])
    if allow is not None:
        headers["Allow"] = allow
    return Response(status.value, status.phrase, headers, body)
