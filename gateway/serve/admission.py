"""Who gets a connection slot, and that every slot is given back: caps one client cannot exhaust.

- Every TCP connection, HTTP or WebSocket, counts from the moment it is accepted. In all there
  may be `total` (by default well below the process's descriptor limit, so that a flood never
  starves the port of descriptors); when they are all taken, the oldest connection that has not
  yet sent a complete request (a half-open one) is closed to make room, so a real request always
  gets in. From one peer address at most `per_peer` (a trusted proxy's own address is exempt: its
  visitors are counted by the address it forwards).
- A WebSocket, once its role is known, takes a slot of that role: viewers up to `max_viewers`,
  operators in a reserve of their own (`max_operators`), so a crowd of viewers never locks the
  operator out. Under `--share` one client (the peer, or the address that a `--trusted-proxy`
  forwards) holds at most `per_client` WebSockets.
- Pings: a peer may send PING_RATE_PER_S a second (bursts of PING_BURST); a flooder is cut.
- Slots are given back in `connection_lost`, which runs exactly once whatever way a connection
  ends (reset, timeout, refused handshake, normal close).
- `socket.accept()` running out of descriptors anyway (other files open) is logged as one line
  per episode, not a traceback per attempt.
- A client (as for `per_client`) opens viewer WebSockets at most `viewer_connects_per_s` a second
  (bursts of `viewer_connect_burst`); past it, 503 (a token holder churning connections).
- Finished connections are collected whatever the GC settings: the gateway freezes what it built
  at start and makes collections rare (cli/main.py), so connections that lived long enough to reach
  the oldest generation were never collected (their objects form cycles). After every
  COLLECT_EVERY_CLOSED closed connections a full collection runs, at most once every
  COLLECT_MIN_INTERVAL_S (`collections` in the snapshot): a pace bounded by the churn, none without.
"""

from __future__ import annotations

import asyncio
import gc
import ipaddress
import math
import sys
import time
from collections import Counter, OrderedDict
from dataclasses import dataclass, field
from typing import Callable

from websockets.asyncio.server import ServerConnection
from websockets.frames import Opcode

from .access import OPERATOR, RateLimiter

OPEN_TIMEOUT_S = 5.0  # a connection that has not finished its request (or handshake) by then is closed
PING_RATE_PER_S, PING_BURST = 2.0, 20.0
DESCRIPTOR_RESERVE = 64  # descriptors kept for files, the serial port, the simulator's pty...
ACCEPT_EPISODE_S = 10.0  # accept() errors closer together than this are one episode (one log line)
COLLECT_EVERY_CLOSED = 100  # closed connections between two full collections ...
COLLECT_MIN_INTERVAL_S = 1.0  # ... and at least this long between them
CONNECT_RATES_KEPT = 4096  # clients whose connect rate is remembered (the least recent forgotten)
VIEWER_CONNECTS_PER_S = 2.0  # under --share (or beyond loopback): a client's viewer connects a second, bursts of 20


NO_RLIMIT_TOTAL = 8192  # where there is no descriptor limit to read (Windows has no `resource`)


def default_total() -> int:
    """Connections in all: the descriptor limit less a reserve (at least 16)."""
    try:
        import resource  # POSIX only
    except ImportError:
        return NO_RLIMIT_TOTAL
    soft, _hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft == resource.RLIM_INFINITY:
        soft = 65536
    return max(16, min(soft - DESCRIPTOR_RESERVE, 60000))


def parse_networks(texts) -> tuple[ipaddress.IPv4Network | ipaddress.IPv6Network, ...]:
    """Addresses or networks (`127.0.0.1`, `10.0.0.0/8`); raises ValueError with the bad one."""
    networks = []
    for text in texts:
        try:
            networks.append(ipaddress.ip_network(text, strict=False))
        except ValueError:
            raise ValueError(f"not an address or network: {text!r}") from None
    return tuple(networks)


def _in(address: str | None, networks) -> bool:
    if not address or not networks:
        return False
    try:
        ip = ipaddress.ip_address(address.split("%", 1)[0])
    except ValueError:
        return False
    return any(ip in net for net in networks)


DEFAULT_MAX_VIEWERS = 200  # viewer connections beyond this get 503 (--max-viewers)


@dataclass
class Limits:
    max_viewers: int = DEFAULT_MAX_VIEWERS
    max_operators: int = 16
    per_client: int | None = None  # WebSockets from one client; None: no cap (not shared, loopback)
    per_peer: int | None = None  # TCP connections from one peer address; None: no cap
    total: int = field(default_factory=default_total)
    trusted_proxies: tuple = ()  # networks whose X-Forwarded-For is believed
    viewer_connects_per_s: float | None = None  # a client's viewer WebSockets opened a second; None: no cap
    viewer_connect_burst: float = 20.0  # ... at once


@dataclass
class AdmissionStats:
    refused: Counter = field(default_factory=Counter)  # reason -> connections refused or cut
    half_open_closed: int = 0
    accept_errors: int = 0
    collections: int = 0  # full collections after closed connections


class Admission:
    """The slots of one listening port (shared by all its streams)."""

    def __init__(self, limits: Limits | None = None) -> None:
        self.limits = limits or Limits()
        self.stats = AdmissionStats()
        self.tcp_by_peer: Counter[str] = Counter()
        self.tcp_open = 0
        self.half_open: OrderedDict[GuardedConnection, None] = OrderedDict()  # oldest first
        self.ws_by_role: Counter[str] = Counter()
        self.ws_by_client: Counter[str] = Counter()
        self._accept_episode: tuple[float, int] | None = None  # (last error time, errors in episode)
        self._connect_rates: OrderedDict[str, RateLimiter] = OrderedDict()  # client -> its viewer connects
        self._closed_since_collect = 0
        self._last_collect = -math.inf
        self._collect_scheduled = False

    # -- TCP ------------------------------------------------------------------------------
    def tcp_opened(self, connection: GuardedConnection, peer: str | None) -> str | None:
        """Counts a new connection; returns why it must be refused, or None."""
        limits = self.limits
        if (limits.per_peer is not None and peer is not None and not _in(peer, limits.trusted_proxies)
                and self.tcp_by_peer[peer] >= limits.per_peer):
            return "per-peer"
        if self.tcp_open >= limits.total:
            if not self.half_open:
                return "total"
            oldest = next(iter(self.half_open))  # make room: an idle connection, not a real request
            self.half_open.pop(oldest)
            self.stats.half_open_closed += 1
            oldest.transport.abort()  # its connection_lost gives its slot back
        self.tcp_open += 1
        if peer is not None:
            self.tcp_by_peer[peer] += 1
        self.half_open[connection] = None
        return None

    def request_received(self, connection: GuardedConnection) -> None:
        self.half_open.pop(connection, None)

    def tcp_closed(self, connection: GuardedConnection, peer: str | None) -> None:
        self.half_open.pop(connection, None)
        self.tcp_open -= 1
        if peer is not None:
            self.tcp_by_peer[peer] -= 1
            if self.tcp_by_peer[peer] <= 0:
                del self.tcp_by_peer[peer]
        self._closed_since_collect += 1
        if self._closed_since_collect >= COLLECT_EVERY_CLOSED and not self._collect_scheduled:
            self._schedule_collect()

    def _schedule_collect(self) -> None:
        """A full collection soon (not inside connection_lost), at the bounded pace."""
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:
            return
        self._collect_scheduled = True
        wait = max(0.0, self._last_collect + COLLECT_MIN_INTERVAL_S - time.monotonic())
        loop.call_later(wait, self._collect)

    def _collect(self) -> None:
        self._collect_scheduled = False
        self._closed_since_collect = 0
        self._last_collect = time.monotonic()
        gc.collect()
        self.stats.collections += 1

    # -- WebSocket roles -----------------------------------------------------------------
    def client_of(self, peer: str | None, forwarded_for: str | None) -> str | None:
        """The client's address: the peer's, or the last hop a trusted proxy forwards."""
        if forwarded_for and _in(peer, self.limits.trusted_proxies):
            last = forwarded_for.split(",")[-1].strip()[:64]
            if last:
                return last
        return peer

    def admit(self, connection: GuardedConnection, slot: str, client: str | None) -> str | None:
        """Takes a WebSocket slot (`operator` or `viewer`) for `client`; returns a refusal or None.
        The slot is given back when the connection closes."""
        limits = self.limits
        counted = client if slot != OPERATOR else None  # the operator's own reserve is its cap
        if counted is not None and limits.viewer_connects_per_s is not None and not self._connect_allowed(counted):
            self.stats.refused["connect-rate"] += 1
            return "too many connections a second from one client; try again in a moment"
        cap = limits.max_operators if slot == OPERATOR else limits.max_viewers
        if self.ws_by_role[slot] >= cap:
            self.stats.refused[f"{slot}-cap"] += 1
            return "too many viewers; try again later" if slot != OPERATOR else "too many operator connections"
        if limits.per_client is not None and counted is not None and self.ws_by_client[counted] >= limits.per_client:
            self.stats.refused["per-client"] += 1
            return f"too many connections from one client (at most {limits.per_client})"
        self.ws_by_role[slot] += 1
        if counted is not None:
            self.ws_by_client[counted] += 1

        def release() -> None:
            self.ws_by_role[slot] -= 1
            if counted is not None:
                self.ws_by_client[counted] -= 1
                if self.ws_by_client[counted] <= 0:
                    del self.ws_by_client[counted]

        connection.on_lost(release)
        return None

    def _connect_allowed(self, client: str) -> bool:
        rates = self._connect_rates
        limiter = rates.get(client)
        if limiter is None:
            limiter = rates[client] = RateLimiter(self.limits.viewer_connects_per_s, self.limits.viewer_connect_burst)
            if len(rates) > CONNECT_RATES_KEPT:
                rates.popitem(last=False)
        rates.move_to_end(client)
        return limiter.allow(time.monotonic())

    def snapshot(self) -> dict:
        return {"tcp_open": self.tcp_open, "half_open": len(self.half_open),
                "websockets": dict(self.ws_by_role), "refused": dict(self.stats.refused),
                "half_open_closed": self.stats.half_open_closed, "accept_errors": self.stats.accept_errors,
                "collections": self.stats.collections}

    # -- accept() errors -----------------------------------------------------------------
    def exception_handler(self, default: Callable) -> Callable:
        """A loop exception handler that turns accept() errors into one line per episode."""

        def handle(loop: asyncio.AbstractEventLoop, context: dict) -> None:
            if "socket.accept() out of system resource" not in str(context.get("message", "")):
                default(loop, context) if default is not None else loop.default_exception_handler(context)
                return
            self.stats.accept_errors += 1
            now = time.monotonic()
            if self._accept_episode is None or now - self._accept_episode[0] > ACCEPT_EPISODE_S:
                error = context.get("exception")
                print(f"imuscope: warning: cannot accept connections: {getattr(error, 'strerror', error)} "
                      f"({self.tcp_open} open, limit {self.limits.total}); retrying", file=sys.stderr, flush=True)
                self._accept_episode = (now, 1)
            else:
                self._accept_episode = (now, self._accept_episode[1] + 1)

        return handle


class GuardedConnection(ServerConnection):
    """A websockets server connection that takes a TCP slot on accept, gives it (and any
    WebSocket slot) back when it is lost, and cuts a ping flooder."""

    admission: Admission  # set by the factory (`connection_factory`)

    def __init__(self, *args, admission: Admission, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.admission = admission
        self.peer: str | None = None
        self._counted = False
        self._on_lost: list[Callable[[], None]] = []
        self._pings = RateLimiter(PING_RATE_PER_S, PING_BURST)
        self._flooded = False

    def on_lost(self, release: Callable[[], None]) -> None:
        self._on_lost.append(release)

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        super().connection_made(transport)
        peername = transport.get_extra_info("peername")
        self.peer = peername[0] if isinstance(peername, tuple) and peername else None
        refusal = self.admission.tcp_opened(self, self.peer)
        if refusal is not None:
            self.admission.stats.refused[refusal] += 1
            transport.abort()
            return
        self._counted = True

    def connection_lost(self, exc: Exception | None) -> None:
        try:
            super().connection_lost(exc)
        finally:
            if self._counted:
                self._counted = False
                self.admission.tcp_closed(self, self.peer)
            releases, self._on_lost = self._on_lost, []
            for release in releases:
                release()

    def process_event(self, event) -> None:
        if self._flooded:
            return  # the rest of a flooder's batch of frames
        if self.request is None:
            self.admission.request_received(self)
        elif getattr(event, "opcode", None) is Opcode.PING and not self._pings.allow(time.monotonic()):
            self._flooded = True
            self.admission.stats.refused["ping-flood"] += 1
            self.transport.abort()
            return
        super().process_event(event)


def connection_factory(admission: Admission) -> Callable[..., GuardedConnection]:
    """The `create_connection` argument of websockets' `serve` for this admission."""

    def create(*args, **kwargs) -> GuardedConnection:
        return GuardedConnection(*args, admission=admission, **kwargs)

    return create
