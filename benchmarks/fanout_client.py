"""One load-generating process: K WebSocket viewers until a common end time; prints a JSON summary.

    python -m benchmarks.fanout_client URL K

It connects its K viewers, prints `ready`, then reads `START_EPOCH_S END_EPOCH_S` from stdin (the
harness starts the window only once every viewer of every process is connected and past its
greeting: a viewer still connecting when the window opens would count as losing samples).

The harness must cost less than what it measures, so each viewer is a bare asyncio Protocol:
- it sends the opening handshake built by websockets' sans-I/O client and checks the 101;
- then it never parses frames or JSON: each chunk the kernel hands over is searched at C speed for
  the `"seq":N,"t":..,"rx":R` of every sample in it (the header bytes of a server frame cannot
  form that text), with the unmatched tail carried over to the next chunk;
- no timer per message: one sleep per process, then every viewer is closed at once.

Every viewer counts the samples it received whose `rx` (the gateway's send-side stamp) lies in
[START, END] and stops at END + GRACE_S (the samples still in flight at END arrive; a viewer more
than GRACE_S behind does not get them); the harness compares each count with what was published in
that window, so a viewer that is seconds behind counts as losing them.
Latency: the time a chunk arrived minus `rx` (same machine, same clock), one sample in ten.
"""

from __future__ import annotations

import asyncio
import json
import re
import sys
import time
from urllib.parse import urlsplit

from websockets.client import ClientProtocol
from websockets.uri import parse_uri

SEQ_RX = re.compile(rb'"seq":(\d+),"t":[-0-9.e]+,"rx":([0-9.]+)')
GRACE_S = 0.5  # ten times the p99 target: a viewer this far behind has lost the samples
CARRY_BYTES = 256  # longer than one seq/t/rx stretch: a match cut by a chunk boundary is found next time


class Viewer(asyncio.Protocol):
    def __init__(self, url: str, start: float, end: float, latencies: list[float]) -> None:
        self.handshake = ClientProtocol(parse_uri(url))
        self.start, self.end, self.latencies = start, end, latencies
        self.opened: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        self.closed = asyncio.get_running_loop().create_future()
        self.upgraded = False
        self.head = b""
        self.carry = b""
        self.received = 0
        self.counted = 0
        self.newest = (-1, 0.0)  # (seq, rx) of the newest sample received in the window
        self.oldest = (-1, 0.0)
        self.transport: asyncio.Transport | None = None

    def connection_made(self, transport: asyncio.Transport) -> None:
        self.transport = transport
        self.handshake.send_request(self.handshake.connect())
        transport.write(b"".join(self.handshake.data_to_send()))

    def data_received(self, data: bytes) -> None:
        if not self.upgraded:
            self.head += data
            end = self.head.find(b"\r\n\r\n")
            if end < 0:
                return
            if not self.head.startswith(b"HTTP/1.1 101"):
                self._fail(ConnectionError(self.head[:60].decode("latin-1")))
                return
            self.upgraded = True
            self.opened.set_result(None)
            data, self.head = self.head[end + 4:], b""
        now = time.time()
        buffer = self.carry + data
        last_end = 0
        for match in SEQ_RX.finditer(buffer):
            last_end = match.end()
            rx = float(match.group(2))
            if not self.start <= rx <= self.end:
                continue
            seq = int(match.group(1))
            self.received += 1
            if seq > self.newest[0]:
                self.newest = (seq, rx)
            if self.oldest[0] < 0 or seq < self.oldest[0]:
                self.oldest = (seq, rx)
            self.counted += 1
            if self.counted % 10 == 0:
                self.latencies.append((now - rx) * 1000.0)
        self.carry = buffer[max(last_end, len(buffer) - CARRY_BYTES):]

    def _fail(self, exc: BaseException) -> None:
        if not self.opened.done():
            self.opened.set_exception(exc)
        if self.transport is not None:
            self.transport.abort()

    def connection_lost(self, exc: Exception | None) -> None:
        if not self.opened.done():
            self.opened.set_exception(exc or ConnectionError("closed during the handshake"))
        if not self.closed.done():
            self.closed.set_result(None)

    def summary(self) -> dict:
        return {"received": self.received, "newest_seq": self.newest[0], "newest_rx": self.newest[1],
                "oldest_seq": self.oldest[0], "oldest_rx": self.oldest[1]}


async def main(url: str, k: int) -> None:
    loop = asyncio.get_running_loop()
    parts = urlsplit(url)
    latencies: list[float] = []
    viewers: list[Viewer] = []
    errors: list[str] = []
    for _ in range(k):
        viewer = Viewer(url, float("inf"), float("-inf"), latencies)  # counts nothing until the window is set
        try:
            await loop.create_connection(lambda v=viewer: v, parts.hostname, parts.port)
            await asyncio.wait_for(viewer.opened, 30)
            viewers.append(viewer)
        except (OSError, ConnectionError, TimeoutError) as exc:
            errors.append(repr(exc))
    print("ready", flush=True)
    line = await loop.run_in_executor(None, sys.stdin.readline)
    start, end = (float(v) for v in line.split())
    for viewer in viewers:
        viewer.start, viewer.end = start, end
    await asyncio.sleep(max(0.0, end + GRACE_S - time.time()))
    for viewer in viewers:
        viewer.transport.abort()
    print(json.dumps({"viewers": [v.summary() for v in viewers], "latency_ms": latencies,
                      "failed": len(errors), "errors": errors[:3]}))


if __name__ == "__main__":
    asyncio.run(main(sys.argv[1], int(sys.argv[2])))
