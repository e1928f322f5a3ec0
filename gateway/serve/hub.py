"""Fan-out of messages to viewers, safe against viewers that stop reading.

websockets' own broadcast writes to every open connection however full its buffer is, and a
stalled viewer's buffer then grows without bound (../shared/notes/websocket-fanout.md). Here each
send first looks at the viewer's transport write buffer:
- under `buffer_cap_bytes`: the message is written;
- over it: the message is skipped for that viewer (an orientation is a state: the next message
  carries the newest one; the viewer sees the skipped samples as a `seq` gap);
- over it for longer than `stall_timeout_s`: the connection is aborted.

Samples are batched: the flusher sends whatever accumulated at most every `batch_interval_s`,
one sample as a `sample` message, several as one `samples` message. At 100 Hz that is one sample
a message; above it, batches. Above MANY_VIEWERS viewers the interval doubles (20 ms), halving the
sends per second.

Each viewer has a `Subscription` (from its URL: `?fields=q` for the orientation alone, `?rate=HZ`
for a display rate): the message for a subscription is encoded and framed once, and the same
bytes are written to the transport of every viewer that has it (websockets would frame it once
per connection: a third of the fan-out's time at 500 viewers).
"""

from __future__ import annotations

import asyncio
import time
from collections import Counter, deque
from dataclasses import dataclass
from typing import Any, Callable

from websockets.asyncio.server import ServerConnection
from websockets.frames import Frame, Opcode
from websockets.protocol import State

from . import wire

BATCH_INTERVAL_S = 0.01
BUFFER_CAP_BYTES = 64 * 1024
STALL_TIMEOUT_S = 2.0
PENDING_LIMIT = 4096
# the most samples in one `samples` message: a starved flusher's backlog (up to PENDING_LIMIT) goes out as
# several messages of ~100 KB, not one of ~1.7 MB that a client's 1 MiB message limit would refuse
MAX_SAMPLES_PER_MESSAGE = 256
MANY_VIEWERS = 200  # above this the batch interval doubles


@dataclass(frozen=True)
class Subscription:
    """What one viewer receives of the samples: every field or the orientation alone (`q`), at
    the stream's rate or decimated to a display rate. Other messages reach every viewer."""

    fields: str = "full"  # "full" | "q"
    rate_hz: float | None = None  # None: every sample

    FIELDS = ("full", "q")
    MIN_RATE_HZ, MAX_RATE_HZ = 1.0, 1000.0

    @classmethod
    def from_query(cls, query: dict[str, list[str]]) -> Subscription:
        """From a URL's query (`parse_qs`); raises ValueError with a sentence for a bad value."""
        fields = (query.get("fields") or ["full"])[0]
        if fields not in cls.FIELDS:
            raise ValueError(f"fields must be one of {', '.join(cls.FIELDS)}")
        rate = (query.get("rate") or [None])[0]
        rate_hz = None
        if rate is not None:
            try:
                rate_hz = float(rate)
            except ValueError:
                rate_hz = float("nan")
            if not cls.MIN_RATE_HZ <= rate_hz <= cls.MAX_RATE_HZ:
                raise ValueError(f"rate must be a number of Hz from {cls.MIN_RATE_HZ:g} to {cls.MAX_RATE_HZ:g}")
        return cls(fields, rate_hz)

    def shape(self, sample: dict[str, Any]) -> dict[str, Any]:
        return wire.compact_sample(sample) if self.fields == "q" else sample


FULL = Subscription()


@dataclass
class Viewer:
    connection: ServerConnection
    subscription: Subscription = FULL
    role: str = "operator"  # "operator" | "viewer": a message may have a version for viewers
    over_cap_since: float | None = None
    skipped_messages: int = 0


class Decimator:
    """Lets through the samples due at a display rate, by sensor time (deterministic: the same
    samples pass however the batches fall; a replay at 2x shows twice the rate on the wall).

    The ticks are `t0 + k / rate_hz` from an integer count k, never a running sum of periods
    (which float rounding slips: at 10 Hz it passed t = 0.31 instead of 0.30). A sample passes
    when it is at or after the next tick (within TOLERANCE_S, a float's slack on a sensor time)
    and before the one after; a sample past that (a gap) starts the ticks again from itself."""

    TOLERANCE_S = 1e-6

    def __init__(self, rate_hz: float) -> None:
        self.rate_hz = rate_hz
        self.period_s = 1.0 / rate_hz
        self.t0: float | None = None  # the tick grid's origin: the first sample, or the one after time went back
        self.k = 0  # the index of the next tick

    def due(self, t: float) -> bool:
        if self.t0 is not None:
            next_t = self.t0 + self.k / self.rate_hz
            if next_t - self.TOLERANCE_S <= t < next_t + self.period_s - self.TOLERANCE_S:  # on schedule
                self.k += 1
                return True
            if next_t - 2 * self.period_s <= t < next_t - self.TOLERANCE_S:  # between ticks
                return False
        self.t0, self.k = t, 1  # the first, one after a gap, or time went back (a replay looped)
        return True


@dataclass
class HubStats:
    messages_sent: int = 0
    messages_skipped: int = 0
    viewers_cut: int = 0
    pending_dropped: int = 0


class Hub:
    def __init__(self, batch_interval_s: float = BATCH_INTERVAL_S, buffer_cap_bytes: int = BUFFER_CAP_BYTES,
                 stall_timeout_s: float = STALL_TIMEOUT_S) -> None:
        self.batch_interval_s = batch_interval_s
        self.buffer_cap_bytes = buffer_cap_bytes
        self.stall_timeout_s = stall_timeout_s
        self.viewers: dict[ServerConnection, Viewer] = {}
        self.stats = HubStats()
        self._pending: deque[dict[str, Any]] = deque()
        self._wake = asyncio.Event()
        # other outputs (an MQTT publisher...): each gets every message in order, and must not block
        self.taps: list[Callable[[dict[str, Any]], None]] = []
        self.tap_errors = 0
        self._decimators: dict[Subscription, Decimator] = {}
        self._subscriptions: Counter[Subscription] = Counter()  # viewers per subscription (kept, not scanned)

    def add(self, connection: ServerConnection, subscription: Subscription = FULL, role: str = "operator") -> None:
        self.remove(connection)
        self.viewers[connection] = Viewer(connection, subscription, role)
        self._subscriptions[subscription] += 1

    def remove(self, connection: ServerConnection) -> None:
        viewer = self.viewers.pop(connection, None)
        if viewer is not None:
            self._subscriptions[viewer.subscription] -= 1
            if self._subscriptions[viewer.subscription] <= 0:
                del self._subscriptions[viewer.subscription]
                self._decimators.pop(viewer.subscription, None)

    def pending_from_seq(self) -> int | None:
        """The seq of the oldest sample not yet sent (None: nothing waiting)."""
        return self._pending[0]["seq"] if self._pending else None

    def publish_sample(self, message: dict[str, Any]) -> None:
        if len(self._pending) >= PENDING_LIMIT:  # the flusher is starved: keep the newest
            self._pending.popleft()
            self.stats.pending_dropped += 1
        self._pending.append(message)
        self._wake.set()
        self._tap(message)

    def publish(self, message: dict[str, Any], for_viewers: dict[str, Any] | None = None) -> None:
        """A non-sample message (status): sent at once, after the samples before it. With
        `for_viewers`, the operator's connections get `message` and viewers (and the taps, which
        reach the public) get that version instead."""
        self._flush()
        if for_viewers is None:
            self.send_text(wire.dumps(message))
        else:
            self.send_text(wire.dumps(message), role="operator")
            self.send_text(wire.dumps(for_viewers), role="viewer")
        self._tap(message if for_viewers is None else for_viewers)

    def publish_history(self, samples: list[dict[str, Any]]) -> None:
        """A `history` of samples played before (a replay's context after a seek), each viewer's in
        its subscription's shape, after the samples before it. Not for the taps: they get the
        samples as they are played."""
        self._flush()
        subscriptions = list(self._subscriptions)
        for subscription in subscriptions:
            text = wire.dumps(wire.history([subscription.shape(s) for s in samples]))
            self.send_text(text, subscription if len(subscriptions) > 1 else None)

    def _tap(self, message: dict[str, Any]) -> None:
        for tap in self.taps:
            try:
                tap(message)
            except Exception:  # noqa: BLE001 - an output's failure is its own, never the viewers'
                self.tap_errors += 1

    async def run(self) -> None:
        """The flusher: runs until cancelled."""
        while True:
            await self._wake.wait()
            self._wake.clear()
            started = time.monotonic()
            self._flush()
            # many viewers: fewer, larger messages (every send costs ~10 us per viewer)
            interval = self.batch_interval_s * (2 if len(self.viewers) > MANY_VIEWERS else 1)
            await asyncio.sleep(max(0.0, interval - (time.monotonic() - started)))

    def _flush(self) -> None:
        if not self._pending:
            return
        batch = list(self._pending)
        self._pending.clear()
        subscriptions = list(self._subscriptions)
        for subscription in subscriptions:
            samples = batch
            if subscription.rate_hz is not None:
                decimator = self._decimators.setdefault(subscription, Decimator(subscription.rate_hz))
                samples = [s for s in batch if decimator.due(s["t"])]
            if not samples:
                continue
            shaped = [subscription.shape(s) for s in samples]
            for start in range(0, len(shaped), MAX_SAMPLES_PER_MESSAGE):
                part = shaped[start:start + MAX_SAMPLES_PER_MESSAGE]
                message = part[0] if len(part) == 1 else wire.samples(part)
                self.send_text(wire.dumps(message), subscription if len(subscriptions) > 1 else None)

    def send_text(self, text: str, subscription: Subscription | None = None, role: str | None = None) -> None:
        """Writes one message to every viewer (of `subscription` / `role`, if given) that keeps up;
        skips or cuts the others. The frame is built once and its bytes written to every transport."""
        frame = Frame(Opcode.TEXT, text.encode()).serialize(mask=False, extensions=[])
        now = time.monotonic()
        sent = 0
        for viewer in list(self.viewers.values()):
            if (subscription is not None and viewer.subscription != subscription) or \
                    (role is not None and viewer.role != role):
                continue
            connection = viewer.connection
            transport = connection.transport
            if transport is None or transport.is_closing() or connection.protocol.state is not State.OPEN:
                continue
            if transport.get_write_buffer_size() <= self.buffer_cap_bytes:
                viewer.over_cap_since = None
                transport.write(frame)
                sent += 1
                continue
            viewer.skipped_messages += 1
            self.stats.messages_skipped += 1
            if viewer.over_cap_since is None:
                viewer.over_cap_since = now
            elif now - viewer.over_cap_since > self.stall_timeout_s:
                transport.abort()  # close() would wait for a buffer that never drains
                self.stats.viewers_cut += 1
                self.remove(viewer.connection)
        self.stats.messages_sent += sent
