"""`ws://HOST:PORT/ws?token=...` (or wss://): another gateway's stream as this one's source.

The connection is outbound, so a gateway behind NAT (a laptop with the board) can feed a public
one that shares it on. The upstream's fused orientation is passed on as it is (no filter runs
again), with its sensor values; its sequence numbers stay, shifted when the upstream restarts so
they keep rising here. When the upstream goes away this source reports `lost` and reconnects
with back-off. The token is never printed: descriptions show the URL without its query.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from urllib.parse import urlsplit, urlunsplit

from websockets.asyncio.client import connect
from websockets.exceptions import InvalidHandshake, InvalidStatus, WebSocketException

from ..sample import ImuSample
from .base import Source, SourceError, SourceEvent, SourceStatus

BACKOFF_START_S = 0.25
BACKOFF_MAX_S = 5.0
MAX_MESSAGE_BYTES = 2**24  # the upstream's history message can be large


def without_query(url: str) -> str:
    parts = urlsplit(url)
    return urlunsplit((parts.scheme, parts.netloc, parts.path, "", ""))


def _vec(value):
    if isinstance(value, list) and len(value) == 3 and all(isinstance(v, (int, float)) for v in value):
        return (float(value[0]), float(value[1]), float(value[2]))
    return None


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
        self.upstream: dict = {}
        self.reconnects = 0
        self._seq_offset = 0
        self._last_seq: int | None = None

    def describe(self) -> dict:
        return {"kind": self.kind, "spec": self.spec, "description": self.description,
                "upstream": self.upstream.get("source")}

    def stats(self) -> dict:
        return {"format": "relay", "upstream": without_query(self.url), "reconnects": self.reconnects}

    async def events(self) -> AsyncIterator[SourceEvent]:
        backoff, state = BACKOFF_START_S, "connected"
        while True:
            try:
                async with connect(self.url, max_size=MAX_MESSAGE_BYTES, open_timeout=10, compression=None) as ws:
                    hello = json.loads(await ws.recv())
                    if not isinstance(hello, dict) or hello.get("type") != "hello" or hello.get("protocol") != 1:
                        raise SourceError("the upstream did not say hello with protocol 1")
                    self.upstream = hello
                    self.rate_hz = hello.get("sample_rate_hz")
                    upstream_desc = (hello.get("source") or {}).get("description", "?")
                    self.description = f"relay of {without_query(self.url)} ({upstream_desc})"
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
            yield SourceStatus("lost", f"{without_query(self.url)}: {reason}")
            state = "reconnected"
            self.reconnects += 1
            await asyncio.sleep(backoff)
            backoff = min(BACKOFF_MAX_S, backoff * 2)

    def _events_of(self, raw) -> list[SourceEvent]:
        try:
            message = json.loads(raw)
        except ValueError:
            return []
        kind = message.get("type") if isinstance(message, dict) else None
        if kind == "sample":
            return [s for s in (self._sample(message),) if s is not None]
        if kind == "samples" and isinstance(message.get("samples"), list):
            return [s for s in map(self._sample, message["samples"]) if s is not None]
        if kind == "status" and message.get("state") in ("connected", "lost", "reconnected", "ended"):
            return [SourceStatus(message["state"], f"upstream: {message.get('detail', '')}")]
        return []  # hello again, history, stats, config...: not samples

    def _sample(self, s) -> ImuSample | None:
        try:
            q = s["q"]
            quat = (float(q["w"]), float(q["x"]), float(q["y"]), float(q["z"]))
            seq, t = int(s["seq"]), float(s["t"])
        except (KeyError, TypeError, ValueError):
            return None
        if self._last_seq is not None and seq + self._seq_offset <= self._last_seq:
            self._seq_offset = self._last_seq + 1 - seq  # the upstream restarted: keep rising
        self._last_seq = seq + self._seq_offset
        return ImuSample(t_s=t, accel_mps2=_vec(s.get("accel_mps2")), gyro_radps=_vec(s.get("gyro_radps")),
                         mag_uT=_vec(s.get("mag_uT")), quat=quat, seq=self._last_seq)
