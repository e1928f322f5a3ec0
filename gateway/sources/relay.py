"""`ws://HOST:PORT/ws?token=...` (or wss://): another gateway's stream as this one's source.

The connection is outbound, so a gateway behind NAT (a laptop with the board) can feed a public
one that shares it on. The upstream's fused orientation is passed on as it is (no filter runs
again), with its sensor values; its sequence numbers stay, shifted when the upstream restarts so
they keep rising here. When the upstream goes away this source reports `lost` and reconnects
with back-off. The token is never printed: descriptions show the URL without its query.

The token need not be on the command line (where `ps` shows it): a URL without `token=` takes it from
the environment variable IMUSCOPE_RELAY_TOKEN, or from the file IMUSCOPE_RELAY_TOKEN_FILE names
(read again at each connection, so a rotated token can be written there).

The upstream is not trusted: its messages are parsed strictly (`wire.loads`: bounded depth, no
NaN / Infinity), every sample is checked field by field (finite numbers, a quaternion of norm
0.5..1.5, normalized; seq an integer 0..2**53; `sample_problem`'s limits) and a bad one dropped and
counted (`rejected`); its status details and hello fields are cut to a bounded length.
"""

from __future__ import annotations

import asyncio
import math
import os
from collections.abc import AsyncIterator
from urllib.parse import parse_qs, quote, urlsplit, urlunsplit

from websockets.asyncio.client import connect
from websockets.exceptions import InvalidHandshake, InvalidStatus, WebSocketException

from ..serve import wire
from ..small_files import read_small_text
from ..quaternion import normalize
from ..sample import MAX_SEQ, QUAT_NORM_MAX, QUAT_NORM_MIN, ImuSample, sample_problem
from .base import Source, SourceError, SourceEvent, SourceStatus
from ..errors import ImuscopeError

BACKOFF_START_S = 0.25
BACKOFF_MAX_S = 5.0
MAX_MESSAGE_BYTES = 2**20  # samples come at most 10 ms to a message; history (ignored) is ~200 KB
MAX_TEXT = 200  # upstream text passed on (status details, hello descriptions), characters
MAX_RATE_HZ = 100_000.0
TOKEN_ENV = "IMUSCOPE_RELAY_TOKEN"
TOKEN_FILE_ENV = "IMUSCOPE_RELAY_TOKEN_FILE"


def without_query(url: str) -> str:
    parts = urlsplit(url)
    return urlunsplit((parts.scheme, parts.netloc, parts.path, "", ""))


class BadSample(ImuscopeError, ValueError):
    """An upstream sample that is not one (missing or ill-typed field, value out of range)."""


def _number(value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise BadSample("not a number")
    out = float(value)  # (an int too large for a float raises OverflowError)
    if not math.isfinite(out):
        raise BadSample("not finite")
    return out


def _vec(value):
    """An [x, y, z] of finite numbers, or None for null; anything else is a BadSample."""
    if value is None:
        return None
    if not isinstance(value, list) or len(value) != 3:
        raise BadSample("not a vector")
    return (_number(value[0]), _number(value[1]), _number(value[2]))


def _quaternion(value):
    if not isinstance(value, dict):
        raise BadSample("no quaternion")
    q = (_number(value.get("w")), _number(value.get("x")), _number(value.get("y")), _number(value.get("z")))
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not QUAT_NORM_MIN <= n <= QUAT_NORM_MAX:
        raise BadSample(f"quaternion norm {n:.3g}")
    return normalize(q)


def _seq(value) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < MAX_SEQ:
        raise BadSample("seq is not an integer in 0..2**53")
    return value


def bounded_text(value, limit: int = MAX_TEXT) -> str:
    """A string from a peer, cut to `limit` characters (anything else: empty)."""
    if not isinstance(value, str):
        return ""
    return value if len(value) <= limit else value[:limit - 3] + "..."


def _token_from_environment() -> str | None:
    """The relay token from IMUSCOPE_RELAY_TOKEN, or the file IMUSCOPE_RELAY_TOKEN_FILE names."""
    token = os.environ.get(TOKEN_ENV)
    if token:
        return token.strip()
    file = os.environ.get(TOKEN_FILE_ENV)
    if not file:
        return None
    try:
        return read_small_text(file).strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise SourceError(f"{TOKEN_FILE_ENV}={file}: cannot read the relay token: "
                          f"{getattr(exc, 'strerror', None) or exc}") from None


class RelaySource(Source):
    kind = "relay"
    sends_fused_quaternions = True

    def __init__(self, url: str, spec: str = "") -> None:
        parts = urlsplit(url)
        if parts.scheme not in ("ws", "wss") or not parts.hostname:
            raise SourceError(f"--source {without_query(url)!r}: give ws://HOST:PORT/ws?token=... or wss://...")
        self.url = url
        self.spec = without_query(spec or url)
        self.description = f"relay of {without_query(url)}"
        self.upstream: dict = {}  # what the upstream's hello said, bounded (see `_accept_hello`)
        self.reconnects = 0
        self.rejected = 0  # upstream messages and samples dropped as malformed or out of range
        self._seq_offset = 0
        self._last_seq: int | None = None
        self._uses_environment_token = "token" not in parse_qs(parts.query)
        if self._uses_environment_token:
            _token_from_environment()  # a token file that cannot be read fails here, at start

    @classmethod
    def from_spec(cls, rest: str, spec: str) -> RelaySource:
        """`ws://HOST:PORT/ws?token=...` or `wss://...`: the spec is the URL."""
        return cls(spec)

    def _connect_url(self) -> str:
        """The URL to connect to: with the token from the environment if the URL has none."""
        token = _token_from_environment() if self._uses_environment_token else None
        if not token:
            return self.url
        parts = urlsplit(self.url)
        query = (parts.query + "&" if parts.query else "") + "token=" + quote(token, safe="")
        return urlunsplit((parts.scheme, parts.netloc, parts.path, query, ""))

    def describe(self) -> dict:
        return {"kind": self.kind, "spec": self.spec, "description": self.description,
                "upstream": self.upstream.get("source")}

    def stats(self) -> dict:
        return {"format": "relay", "upstream": without_query(self.url), "reconnects": self.reconnects,
                "rejected": self.rejected}

    def _accept_hello(self, raw) -> None:
        """Checks the upstream's hello and keeps only what this source needs, bounded."""
        hello = wire.loads(raw)
        if not isinstance(hello, dict) or hello.get("type") != "hello" or type(hello.get("protocol")) is not int \
                or hello.get("protocol") != 1:
            raise SourceError("the upstream did not say hello with protocol 1")
        source = hello.get("source") if isinstance(hello.get("source"), dict) else {}
        rate = hello.get("sample_rate_hz")
        try:
            rate = _number(rate) if rate is not None else None
        except BadSample:
            rate = None
        self.upstream = {"source": {"kind": bounded_text(source.get("kind"), 40),
                                    "description": bounded_text(source.get("description"))}}
        self.rate_hz = rate if rate is not None and 0.0 < rate <= MAX_RATE_HZ else None
        upstream_desc = self.upstream["source"]["description"] or "?"
        self.description = bounded_text(f"relay of {without_query(self.url)} ({upstream_desc})", 2 * MAX_TEXT)

    async def events(self) -> AsyncIterator[SourceEvent]:
        backoff, state = BACKOFF_START_S, "connected"
        while True:
            try:
                async with connect(self._connect_url(), max_size=MAX_MESSAGE_BYTES, open_timeout=10,
                                   compression=None) as ws:
                    self._accept_hello(await ws.recv())
                    yield SourceStatus(state, self.description)
                    backoff = BACKOFF_START_S
                    async for raw in ws:
                        for event in self._events_of(raw):
                            yield event
                reason = "the upstream closed the connection"
            except InvalidStatus as exc:
                reason = f"the upstream refused the connection ({exc.response.status_code}: wrong token?)"
            except (OSError, InvalidHandshake, WebSocketException, SourceError, ValueError, TimeoutError) as exc:
                reason = f"{type(exc).__name__}: {exc}"
            yield SourceStatus("lost", bounded_text(f"{without_query(self.url)}: {reason}", 2 * MAX_TEXT))
            state = "reconnected"
            self.reconnects += 1
            await asyncio.sleep(backoff)
            backoff = min(BACKOFF_MAX_S, backoff * 2)

    def _events_of(self, raw) -> list[SourceEvent]:
        """The samples and state changes in one upstream message; never raises (a message that is
        not strict, bounded JSON, and each bad sample, counts in `rejected`)."""
        try:
            message = wire.loads(raw)
        except wire.WireError:
            self.rejected += 1
            return []
        kind = message.get("type") if isinstance(message, dict) else None
        if kind == "sample":
            return [s for s in (self._sample(message),) if s is not None]
        if kind == "samples" and isinstance(message.get("samples"), list):
            return [s for s in map(self._sample, message["samples"]) if s is not None]
        if kind == "status" and message.get("state") in ("connected", "lost", "reconnected", "ended"):
            return [SourceStatus(message["state"], f"upstream: {bounded_text(message.get('detail'))}")]
        return []  # hello again, history, stats, config...: not samples

    def _sample(self, s) -> ImuSample | None:
        try:
            if not isinstance(s, dict):
                raise BadSample("not an object")
            sample = ImuSample(t_s=_number(s.get("t")), accel_mps2=_vec(s.get("accel_mps2")),
                               gyro_radps=_vec(s.get("gyro_radps")), mag_uT=_vec(s.get("mag_uT")),
                               quat=_quaternion(s.get("q")), seq=_seq(s.get("seq")))
            if sample_problem(sample) is not None:
                raise BadSample(sample_problem(sample))
        except (BadSample, OverflowError, ValueError):
            self.rejected += 1
            return None
        seq = sample.seq
        if self._last_seq is not None and seq + self._seq_offset <= self._last_seq:
            self._seq_offset = self._last_seq + 1 - seq  # the upstream restarted: keep rising
        self._last_seq = seq + self._seq_offset
        return ImuSample(sample.t_s, sample.accel_mps2, sample.gyro_radps, sample.mag_uT, sample.quat, self._last_seq)
