"""One port: the dashboard at `/`, the WebSocket at `/ws`, a health check at `/healthz`.

Data flows one way: source -> pipeline (filter, tare, record) -> hub -> viewers (a `Stream`,
gateway/stream.py). Here: the `Server` that owns the streams of one port: the viewer side of each
(its hello and history, roles, the control messages, every one validated and answered) and the
HTTP routes of the port; `serve_streams` serves a list of streams on one port.
"""

from __future__ import annotations

import asyncio
import http
import inspect
import time
import weakref
from urllib.parse import parse_qs, urlsplit
from pathlib import Path
from typing import Any

from websockets.asyncio.server import ServerConnection, serve
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from . import wire
from .access import OPERATOR, VIEWER, AccessPolicy, RateLimiter
from .admission import DEFAULT_MAX_VIEWERS, OPEN_TIMEOUT_S, Admission, Limits, connection_factory
from .redact import public_text
from ..outputs import foxglove_relay
from .single_headers import SingleHeaders
from .http_routes import static_response
from .http_response import make_response as _response
from .dashboard_root import dashboard_root
from ..outputs.recordings_http import is_recordings_path, recordings_response
from .hub import FULL, Subscription
from ..stream import RateMeter, Stream, StreamRegistry  # noqa: F401 - RateMeter: tests import it from here

PROTOCOL_VERSION = wire.PROTOCOL_VERSION
WEB_ROOT = dashboard_root()
MAX_CLIENT_MESSAGE_BYTES = 4096
CLIENT_MESSAGE_MAX_DEPTH = 8  # control messages are flat objects
CLOSE_TIMEOUT_S = 2.0  # a closing handshake that takes longer (a peer that does not read) is cut
CONTROL_RATE_PER_S, CONTROL_BURST = 5.0, 10.0  # client messages per connection
CONTROL_ABUSE_LIMIT = 50  # refused messages before the connection is closed (1008)


class Server:
    """One port and the streams it serves (`/ws?stream=NAME` picks one; default: the first): the
    viewers of each (roles, subscriptions, their hello and history, their control messages), the
    HTTP routes, and the streams' features opened once the port is bound and closed with it.
    The streams are plain `Stream`s (gateway/stream.py, put together by gateway/assemble.py)."""

    def __init__(self, streams: list[Stream], access: AccessPolicy | None = None,
                 admission: Admission | None = None, web_root: Path = WEB_ROOT,
                 max_viewers: int = DEFAULT_MAX_VIEWERS) -> None:
        self.registry = StreamRegistry(streams)
        self.access = access or AccessPolicy()
        self.admission = admission or Admission(Limits(max_viewers=max_viewers))  # one port, one set of slots
        self.web_root = web_root
        self.roles: weakref.WeakKeyDictionary[ServerConnection, str] = weakref.WeakKeyDictionary()  # at handshake
        self.subscriptions: weakref.WeakKeyDictionary[ServerConnection, Subscription] = weakref.WeakKeyDictionary()
        self.chosen: weakref.WeakKeyDictionary[ServerConnection, Stream] = weakref.WeakKeyDictionary()
        self.single_headers = SingleHeaders()
        # the port's own control messages, beside each stream's (gateway/stream.py, its features)
        self.controls = {"rotate_viewer_token": lambda request: self.rotate_viewer_token()}

    # -- the viewer side -------------------------------------------------------------------
    async def handle_viewer(self, stream: Stream, connection: ServerConnection) -> None:
        role = self.roles.get(connection, VIEWER)
        limiter = RateLimiter(CONTROL_RATE_PER_S, CONTROL_BURST)
        try:  # everything inside: a peer that resets at any point leaves no trace in the hub
            await connection.send(wire.dumps(stream.hello(role, self.access.share)))
            # a late joiner's charts fill at once: the recent samples (decimated), the newest last; those
            # still waiting in the hub reach it live (it is added before the next flush)
            waiting = stream.hub.pending_from_seq()
            subscription = self.subscriptions.get(connection, FULL)
            history = [subscription.shape(m) for m in stream.history if waiting is None or m["seq"] < waiting]
            stream.hub.add(connection, subscription, role)
            await connection.send(wire.dumps(wire.history(history)))
            for feature in list(stream.features.values()):  # what was broadcast once (a replay's curves)
                for greeting in feature.greeting():
                    await connection.send(wire.dumps(greeting))
            async for message in connection:
                if not limiter.allow(time.monotonic()):
                    if limiter.refused > CONTROL_ABUSE_LIMIT:
                        await connection.close(1008, "too many messages")
                        break
                    reply = _error("rate-limited", f"at most {CONTROL_RATE_PER_S:g} messages a second")
                else:
                    reply = self.handle_client_message(stream, message, role)
                    if inspect.isawaitable(reply):  # a handler whose work runs off the event loop (a seek)
                        reply = await reply
                await connection.send(wire.dumps(reply))
        except ConnectionClosed:
            pass
        finally:
            stream.hub.remove(connection)
            self.roles.pop(connection, None)

    def handle_client_message(self, stream: Stream, message: str | bytes, role: str = OPERATOR):
        """Validates one client message to `stream` and answers it (`ack` or `error`, or an
        awaitable of one from a handler whose work must not hold the event loop); never raises."""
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
        handler = stream.controls.get(kind) or self.controls.get(kind)
        if handler is None:
            known = [*stream.controls, *self.controls]
            return _error("unknown-type", f"unknown message type {kind[:40]!r}; known: {', '.join(known)}")
        return handler(request)

    def rotate_viewer_token(self) -> dict[str, Any]:
        """A new viewer token; viewers holding the old one are disconnected (policy close)."""
        token = self.access.rotate_viewer_token()
        for connection, role in list(self.roles.items()):  # the token is the same for every stream
            if role == VIEWER:
                asyncio.ensure_future(connection.close(1008, "viewer token rotated"))
        return wire.ack("rotate_viewer_token", viewer_token=token)

    # -- plain HTTP on the same port -------------------------------------------------------
    def process_request(self, connection: ServerConnection, request: Request) -> Response | None:
        """Every request: the stream it names (`?stream=NAME`), then `stream_request`."""
        if (refused := self.single_headers.refusal(request, (connection.remote_address or (None,))[0])) is not None:
            return refused  # two Host, Origin or X-Forwarded-For headers: before anything reads them
        names = parse_qs(urlsplit(request.path).query).get("stream")
        stream = self.registry.get(names[0]) if names else self.registry.default
        if stream is None:
            refused = host_refusal(self.access, request)
            if refused is not None:
                return refused
            # the names are the operator's to know
            known = (f"; streams: {', '.join(self.registry.names())}"
                     if self.access.role_of(request.path) == OPERATOR else "")
            return _response(http.HTTPStatus.NOT_FOUND, "text/plain; charset=utf-8",
                             f"no stream {public_text(names[0], 40)!r}{known}\n".encode())
        self.chosen[connection] = stream
        return self.stream_request(stream, connection, request)

    def stream_request(self, stream: Stream, connection: ServerConnection, request: Request) -> Response | None:
        """The Host first (DNS rebinding), then the path. /ws: Origin, token, a slot."""
        path = request.path.split("?", 1)[0]
        refused = host_refusal(self.access, request)
        if refused is not None:
            return refused
        role = self.access.role_of(request.path)
        if path == foxglove_relay.ROUTE and foxglove_port(stream) is None:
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
            # `token`: a page whose WebSocket was refused (a browser sees only a close) asks here why
            body = (self.health(stream) if role == OPERATOR
                    else {"status": "ok", "token": "refused" if role is None else "accepted"})
            response = _response(http.HTTPStatus.OK, "application/json", wire.dumps(body).encode())
            if request.method == "HEAD":
                response.body = b""
            return response
        if is_recordings_path(path):  # operator only; a coroutine (the file work runs in a thread)
            return recordings_response(self.access, stream, request)
        return static_response(self.web_root, request.method, path, request.headers)

    def health(self, stream: Stream) -> dict[str, Any]:
        """/healthz for the operator: the stream's whole state and the port's connections."""
        return {**stream.health(), "connections": self.admission.snapshot()}

    # -- running -----------------------------------------------------------------------------
    async def _handler(self, connection: ServerConnection) -> None:
        stream = self.chosen[connection]
        if connection.request.path.split("?", 1)[0] == foxglove_relay.ROUTE:
            await foxglove_relay.relay(connection, foxglove_port(stream))  # admitted like a /ws viewer
        else:
            await self.handle_viewer(stream, connection)

    @staticmethod
    def _select_subprotocol(connection: ServerConnection, offered) -> str | None:
        if connection.request.path.split("?", 1)[0] == foxglove_relay.ROUTE:
            return foxglove_relay.choose_subprotocol(offered)
        return None  # /ws speaks the wire protocol without a subprotocol

    async def run(self, host: str, port: int, on_ready=None, ssl_context=None) -> None:
        """Serves until cancelled. Once the port is bound, every stream's features open (one that
        cannot raises its error out of here), then `on_ready(port)`; at the end they close."""
        loop = asyncio.get_running_loop()
        loop.set_exception_handler(self.admission.exception_handler(loop.get_exception_handler()))
        async with serve(self._handler, host, port, process_request=self.process_request, compression=None,
                         max_size=MAX_CLIENT_MESSAGE_BYTES, ssl=ssl_context, close_timeout=CLOSE_TIMEOUT_S,
                         open_timeout=OPEN_TIMEOUT_S, create_connection=connection_factory(self.admission),
                         select_subprotocol=self._select_subprotocol) as server:
            try:
                for stream in self.registry:
                    stream.open_features()
                if on_ready is not None:
                    on_ready(server.sockets[0].getsockname()[1])
                async with asyncio.TaskGroup() as tasks:
                    for stream in self.registry:
                        tasks.create_task(stream.tasks())
            finally:
                for stream in reversed(self.registry.streams):
                    stream.close_features()


def foxglove_port(stream: Stream) -> int | None:
    """The port of the stream's Foxglove server behind /foxglove (--foxglove), if it has one."""
    feature = stream.feature("foxglove")
    return None if feature is None else feature.port


async def serve_streams(streams: list[Stream], host: str, port: int, on_ready=None, ssl_context=None,
                        access: AccessPolicy | None = None, admission: Admission | None = None,
                        web_root: Path = WEB_ROOT) -> None:
    """One port for one or several streams (devices): `/ws?stream=NAME` picks one (default: the
    first); the dashboard, /healthz and every other path are the same for all."""
    server = Server(streams, access=access, admission=admission, web_root=web_root)
    await server.run(host, port, on_ready=on_ready, ssl_context=ssl_context)


def host_refusal(access: AccessPolicy, request: Request) -> Response | None:
    """421 for a Host that does not name this gateway (DNS rebinding), else None."""
    host = request.headers.get("Host")
    if access.host_allowed(host):
        return None
    return _response(http.HTTPStatus.MISDIRECTED_REQUEST, "text/plain; charset=utf-8",
                     f"this gateway does not answer to the host {public_text(host or '', 60)!r}; "
                     "its operator can allow it with --allow-host NAME\n".encode())


_error = wire.error


__all__ = ["RateMeter", "Server", "StreamRegistry", "WEB_ROOT", "foxglove_port", "host_refusal", "serve_streams"]
