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
"""

from __future__ import annotations

import asyncio
import json
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from websockets.asyncio.server import ServerConnection, broadcast

BATCH_INTERVAL_S = 0.01
BUFFER_CAP_BYTES = 64 * 1024
STALL_TIMEOUT_S = 2.0
PENDING_LIMIT = 4096
MANY_VIEWERS = 200  # above this the batch interval doubles


@dataclass
class Viewer:
    connection: ServerConnection
    over_cap_since: float | None = None
    skipped_messages: int = 0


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

    def add(self, connection: ServerConnection) -> None:
        self.viewers[connection] = Viewer(connection)

    def remove(self, connection: ServerConnection) -> None:
        self.viewers.pop(connection, None)

    def pending_from_seq(self) -> int | None:
        """The seq of the oldest sample not yet sent (None: nothing waiting)."""
        return self._pending[0]["seq"] if self._pending else None

    def publish_sample(self, message: dict[str, Any]) -> None:
        if len(self._pending) >= PENDING_LIMIT:  # the flusher is starved: keep the newest
            self._pending.popleft()
            self.stats.pending_dropped += 1
        self._pending.append(message)
        self._wake.set()

    def publish(self, message: dict[str, Any]) -> None:
        """A non-sample message (status): sent at once, after the samples before it."""
        self._flush()
        self.send_text(json.dumps(message, separators=(",", ":")))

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
        if len(self._pending) == 1:
            message = self._pending.popleft()
        else:
            batch = list(self._pending)
            self._pending.clear()
            message = {"type": "samples", "samples": batch}
        self.send_text(json.dumps(message, separators=(",", ":")))

    def send_text(self, text: str) -> None:
        """Writes one message to every viewer that keeps up; skips or cuts the others."""
        now = time.monotonic()
        ready = []
        for viewer in list(self.viewers.values()):
            transport = viewer.connection.transport
            if transport is None or transport.is_closing():
                continue
            if transport.get_write_buffer_size() <= self.buffer_cap_bytes:
                viewer.over_cap_since = None
                ready.append(viewer.connection)
                continue
            viewer.skipped_messages += 1
            self.stats.messages_skipped += 1
            if viewer.over_cap_since is None:
                viewer.over_cap_since = now
            elif now - viewer.over_cap_since > self.stall_timeout_s:
                transport.abort()  # close() would wait for a buffer that never drains
                self.stats.viewers_cut += 1
                self.remove(viewer.connection)
        if ready:
            broadcast(ready, text)
            self.stats.messages_sent += len(ready)
