"""One port: the dashboard at `/`, the WebSocket at `/ws`, a health check at `/healthz`.

Data flows one way: source -> pipeline (filter, tare, record) -> hub -> viewers. Viewers may send
small control messages (`tare`, `untare`); every one is validated and answered.
"""

from __future__ import annotations

import asyncio
import http
import json
import mimetypes
import time
import weakref
from collections import deque
from urllib.parse import parse_qs, urlsplit
from pathlib import Path
from typing import Any

from websockets.asyncio.server import ServerConnection, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from . import __version__
from .filters import FILTERS, make_filter
from .access import OPERATOR, VIEWER, AccessPolicy, RateLimiter, token_of
from .hub import Hub
from .live_calibration import LiveCalibration, wire_summary
from .pipeline import Pipeline
from .sample import ImuSample
from .sources import Source, SourceStatus

PROTOCOL_VERSION = 1
WEB_ROOT = Path(__file__).resolve().parent.parent / "web"
VENDOR = {"/vendor/three/": "node_modules/three/", "/vendor/uplot/": "node_modules/uplot/"}
# every filter a viewer may choose, with its default parameters (the same for every hello)
FILTER_CATALOG = [{"name": name, "params": make_filter(name).describe()["params"]} for name in FILTERS]
MAX_CLIENT_MESSAGE_BYTES = 4096
CLOSE_TIMEOUT_S = 2.0  # a closing handshake that takes longer (a peer that does not read) is cut
MAX_VIEWERS = 200  # connections beyond this get 503 (--max-viewers)
CONTROL_RATE_PER_S, CONTROL_BURST = 5.0, 10.0  # client messages per connection
CONTROL_ABUSE_LIMIT = 50  # refused messages before the connection is closed (1008)
HISTORY_RATE_HZ, HISTORY_S = 50.0, 10.0  # what a late joiner gets: 10 s at up to 50 samples/s
HISTORY_SAMPLES = int(HISTORY_RATE_HZ * HISTORY_S)
STATS_INTERVAL_S = 1.0
UNITS = {"t": "s", "rx": "s (unix time)", "accel_mps2": "m/s^2", "gyro_radps": "rad/s",
         "mag_uT": "uT", "euler_deg": "deg"}
mimetypes.add_type("text/javascript", ".js")
mimetypes.add_type("text/javascript", ".mjs")


class RateMeter:
    """Samples per second over the last `window_s` seconds of arrivals."""

    def __init__(self, window_s: float = 2.0) -> None:
        self.window_s = window_s
        self._times: deque[float] = deque()

    def tick(self, now: float) -> None:
        self._times.append(now)
        while self._times and now - self._times[0] > self.window_s:
            self._times.popleft()

    def rate_hz(self, now: float) -> float:
        while self._times and now - self._times[0] > self.window_s:
            self._times.popleft()
        return len(self._times) / self.window_s


class Gateway:
    def __init__(self, source: Source, pipeline: Pipeline, hub: Hub | None = None,
                 web_root: Path = WEB_ROOT, calibration: LiveCalibration | None = None,
                 access: AccessPolicy | None = None, max_viewers: int = MAX_VIEWERS, name: str = "main") -> None:
        self.name = name  # the stream's name (?stream=NAME) when one gateway serves several devices
        self.peers: list[Gateway] = [self]  # every stream on this port (set by serve_streams)
        self.source = source
        self.access = access or AccessPolicy()
        self.max_viewers = max_viewers
        self.roles: weakref.WeakKeyDictionary[ServerConnection, str] = weakref.WeakKeyDictionary()  # at handshake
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
        self.recording_error: str | None = None
        self._announced_fused = source.sends_fused_quaternions

    # -- the source side -------------------------------------------------------------------
    async def pump(self) -> None:
        async for event in self.source.events():
            if isinstance(event, SourceStatus):
                self._on_status(event)
            else:
                self._on_sample(event)

    def _on_status(self, status: SourceStatus) -> None:
        self.source_state, self.source_detail = status.state, status.detail
        self.hub.publish({"type": "status", "state": status.state, "detail": status.detail,
                          "rx": round(time.time(), 6)})

    def _on_sample(self, sample: ImuSample) -> None:
        if self.source.sends_fused_quaternions != self._announced_fused:
            # the serial format became known with the first bytes: tell viewers whether a filter runs
            self._announced_fused = self.source.sends_fused_quaternions
            self._publish_config()
        try:
            message = self.pipeline.process(sample, time.time())
        except OSError as exc:  # the recording failed (disk full...): keep streaming, keep the file
            self._stop_recording(exc)
            message = self.pipeline.process(sample, time.time())
        self.rate.tick(time.monotonic())
        self.hub.publish_sample(message)
        if message["seq"] % self._history_every == 0:
            self.history.append(message)

    def _stop_recording(self, exc: OSError) -> None:
        recorder, self.pipeline.recorder = self.pipeline.recorder, None
        self.recording_error = f"recording to {recorder.path} stopped: {exc}"
        print(f"imuscope: {self.recording_error}; the rows written so far are kept", flush=True)
        try:
            recorder.close()
        except OSError:
            pass
        self.hub.publish({"type": "status", "state": self.source_state, "detail": self.recording_error,
                          "rx": round(time.time(), 6)})

    # -- the viewer side -------------------------------------------------------------------
    def hello(self) -> dict[str, Any]:
        return {
            "type": "hello",
            "protocol": PROTOCOL_VERSION,
            "gateway": f"imuscope {__version__}",
            "stream": self.name,
            "streams": self.streams(),
            "source": self.source.describe(),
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
        hello = {**self.hello(), "role": role, "shared": self.access.share}
        await connection.send(json.dumps(hello, separators=(",", ":")))
        # a late joiner's charts fill at once: the recent samples (decimated), the newest last; those
        # still waiting in the hub reach it live (it is added before the next flush)
        waiting = self.hub.pending_from_seq()
        history = [m for m in self.history if waiting is None or m["seq"] < waiting]
        self.hub.add(connection)
        await connection.send(json.dumps({"type": "history", "samples": history}, separators=(",", ":")))
        limiter = RateLimiter(CONTROL_RATE_PER_S, CONTROL_BURST)
        try:
            async for message in connection:
                if not limiter.allow(time.monotonic()):
                    if limiter.refused > CONTROL_ABUSE_LIMIT:
                        await connection.close(1008, "too many messages")
                        break
                    reply = _error("rate-limited", f"at most {CONTROL_RATE_PER_S:g} messages a second")
                else:
                    reply = self.handle_client_message(message, role)
                await connection.send(json.dumps(reply, separators=(",", ":")))
        except ConnectionClosed:
            pass
        finally:
            self.hub.remove(connection)
            self.roles.pop(connection, None)

    def handle_client_message(self, message: str | bytes, role: str = OPERATOR) -> dict[str, Any]:
        """Validates one client message and answers it (`ack` or `error`); never raises."""
        if isinstance(message, bytes):
            return _error("bad-message", "send JSON text messages, not binary")
        try:
            request = json.loads(message)
        except ValueError:
            return _error("bad-json", "the message is not valid JSON")
        if not isinstance(request, dict) or not isinstance(request.get("type"), str):
            return _error("bad-message", 'expected an object with a "type" string')
        kind = request["type"]
        if role != OPERATOR:
            return _error("forbidden", "this is a shared, read-only view: only the operator controls the gateway")
        if kind == "rotate_viewer_token":
            return self.rotate_viewer_token()
        if kind == "tare":
            return {"type": "ack", "request": "tare", "tare_yaw_deg": round(self.pipeline.tare(), 3),
                    "from_seq": self.pipeline.next_seq}
        if kind == "untare":
            self.pipeline.untare()
            return {"type": "ack", "request": "untare", "tare_yaw_deg": 0.0, "from_seq": self.pipeline.next_seq}
        if kind in ("set_filter", "compare"):
            name = request.get("name")
            if not ((isinstance(name, str) and name in FILTERS) or (kind == "compare" and name is None)):
                return _error("bad-value", f'"name" must be one of {", ".join(FILTERS)}'
                              + (" or null" if kind == "compare" else ""))
            if kind == "set_filter":
                self.pipeline.set_filter(name)
            else:
                self.pipeline.set_compare(name)
            self._publish_config()
            return {"type": "ack", "request": kind, "name": name, "from_seq": self.pipeline.next_seq}
        if kind == "calibrate":
            if self.calibration is None:
                return _error("calibration", "this gateway runs without calibration")
            reply = self.calibration.handle(request)
            if reply["type"] == "ack" and request.get("action") == "save":
                self.pipeline.calibration = self.calibration.calibration
                self._publish_config()
            return reply
        return _error("unknown-type", f"unknown message type {kind[:40]!r}; known: tare, untare, set_filter, "
                                      "compare, calibrate")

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
        path = request.path.split("?", 1)[0]
        peer = connection.remote_address[0] if connection.remote_address else None
        role = self.access.role(token_of(request.path), peer)
        if path == "/ws":
            if not self.access.origin_allowed(request.headers.get("Origin"), request.headers.get("Host")):
                return _response(http.HTTPStatus.FORBIDDEN, "text/plain; charset=utf-8", b"origin not allowed\n")
            if role is None:
                return _response(http.HTTPStatus.UNAUTHORIZED, "text/plain; charset=utf-8",
                                 b"a valid token is needed: open the link the operator shared\n")
            if len(self.hub.viewers) >= self.max_viewers:
                return _response(http.HTTPStatus.SERVICE_UNAVAILABLE, "text/plain; charset=utf-8",
                                 b"too many viewers; try again later\n")
            self.roles[connection] = role
            return None  # continue with the WebSocket handshake
        if path == "/healthz":
            body = self.health() if role == OPERATOR else {"status": "ok"}
            return _response(http.HTTPStatus.OK, "application/json", json.dumps(body).encode())
        return self._static(path)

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
            "link": self.source.stats(),
            "viewers": len(self.hub.viewers),
            "hub": vars(self.hub.stats),
            "recording": None if self.pipeline.recorder is None else str(self.pipeline.recorder.path),
            "recording_error": self.recording_error,
            "uptime_s": round(now - self.started, 3),
            "stream": self.name,
            "streams": [g.name for g in self.peers],
        }

    def _static(self, path: str) -> Response:
        if path == "/":
            path = "/index.html"
        for prefix, folder in VENDOR.items():
            if path.startswith(prefix):
                base = (self.web_root / folder).resolve()
                relative = path[len(prefix):]
                break
        else:
            base, relative = self.web_root.resolve(), path.lstrip("/")
            if relative.startswith("node_modules"):
                return _not_found(path)
        target = (base / relative).resolve()
        if not target.is_relative_to(base) or not target.is_file():
            return _not_found(path)
        content_type = mimetypes.guess_type(target.name)[0] or "application/octet-stream"
        return _response(http.HTTPStatus.OK, content_type, target.read_bytes())

    def stats_message(self) -> dict[str, Any]:
        fused = self.pipeline.fused_upstream
        return {"type": "stats", "rate_hz": round(self.rate.rate_hz(time.monotonic()), 2),
                "samples": self.pipeline.samples, "viewers": len(self.hub.viewers), "link": self.source.stats(),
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
            tasks.create_task(self.pump())
            tasks.create_task(self.publish_stats())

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
            return _response(http.HTTPStatus.NOT_FOUND, "text/plain; charset=utf-8",
                             f"no stream {names[0][:40]!r}; streams: {', '.join(by_name)}\n".encode())
        chosen[connection] = gateway
        return gateway.process_request(connection, request)

    async def handler(connection: ServerConnection) -> None:
        await chosen[connection].handle_viewer(connection)

    async with serve(handler, host, port, process_request=process_request, compression=None,
                     max_size=MAX_CLIENT_MESSAGE_BYTES, ssl=ssl_context, close_timeout=CLOSE_TIMEOUT_S) as server:
        if on_ready is not None:
            on_ready(server.sockets[0].getsockname()[1])
        async with asyncio.TaskGroup() as tasks:
            for g in gateways:
                tasks.create_task(g.tasks())


def _error(code: str, detail: str) -> dict[str, Any]:
    return {"type": "error", "error": code, "detail": detail}


def _response(status: http.HTTPStatus, content_type: str, body: bytes) -> Response:
    headers = Headers([("Content-Type", content_type), ("Content-Length", str(len(body))),
                       ("Cache-Control", "no-cache"), ("X-Content-Type-Options", "nosniff")])
    return Response(status.value, status.phrase, headers, body)


def _not_found(path: str) -> Response:
    return _response(http.HTTPStatus.NOT_FOUND, "text/plain; charset=utf-8", f"not found: {path}\n".encode())
