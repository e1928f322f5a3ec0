"""One load-generating process: K WebSocket viewers until a common end time; prints a JSON summary.

    python -m benchmarks.fanout_client URL K START_EPOCH_S END_EPOCH_S

The harness must cost less than what it measures:
- each viewer does the opening handshake with websockets' sans-I/O client protocol and then reads
  the server's (unmasked, unfragmented) text frames straight off an asyncio stream;
- one `asyncio.timeout_at()` per viewer for the whole run (not a timer per frame: `wait_for` makes a
  task and a timer per message on Python 3.11, a fifth of the client's CPU);
- only `seq` and `rx` are read from each sample, with a byte search; one message in ten is parsed
  whole, to check that the search reads what JSON says.

Every viewer of every process stops at END_EPOCH_S and counts the samples it received whose `rx`
(the gateway's send-side stamp) lies in [START, END]; the harness compares each count with what
the gateway published in that window, so a viewer that is seconds behind counts as losing them.
Latency: receive time minus `rx` (same machine, same clock), one sample in ten.
"""

from __future__ import annotations

import asyncio
import json
import re
import struct
import sys
import time
from urllib.parse import urlsplit

from websockets.client import ClientProtocol
from websockets.uri import parse_uri

SEQ_RX = re.compile(rb'"seq":(\d+),"t":[-0-9.e]+,"rx":([0-9.]+)')


async def open_viewer(url: str) -> tuple[asyncio.StreamReader, asyncio.StreamWriter, bytes]:
    parts = urlsplit(url)
    reader, writer = await asyncio.open_connection(parts.hostname, parts.port)
    protocol = ClientProtocol(parse_uri(url))
    protocol.send_request(protocol.connect())
    writer.write(b"".join(protocol.data_to_send()))
    buffered = b""
    while protocol.handshake_exc is None and protocol.state.name == "CONNECTING":
        data = await reader.read(65536)
        if not data:
            raise ConnectionError("closed during the handshake")
        protocol.receive_data(data)
        buffered += data
    if protocol.handshake_exc is not None:
        raise protocol.handshake_exc
    rest = buffered[buffered.find(b"\r\n\r\n") + 4:]  # bytes after the HTTP response: the first frames
    return reader, writer, rest


class FrameReader:
    """Text frames off a stream, without a copy per read where it can be avoided."""

    def __init__(self, reader: asyncio.StreamReader, pending: bytes) -> None:
        self.reader = reader
        self.pending = bytearray(pending)

    async def _need(self, n: int) -> None:
        while len(self.pending) < n:
            chunk = await self.reader.read(262144)
            if not chunk:
                raise ConnectionError("closed")
            self.pending += chunk

    async def frame(self) -> bytes:
        await self._need(2)
        length, header = self.pending[1] & 0x7F, 2
        if length == 126:
            await self._need(4)
            length, header = struct.unpack_from("!H", self.pending, 2)[0], 4
        elif length == 127:
            await self._need(10)
            length, header = struct.unpack_from("!Q", self.pending, 2)[0], 10
        await self._need(header + length)
        payload = bytes(self.pending[header:header + length])
        del self.pending[:header + length]
        return payload


async def viewer(url: str, start: float, end: float, out: list, latencies: list) -> None:
    reader, writer, rest = await open_viewer(url)
    frames = FrameReader(reader, rest)
    received = 0
    newest = (-1, 0.0)  # (seq, rx) of the newest sample received in the window
    oldest = (-1, 0.0)
    loop = asyncio.get_running_loop()
    try:
        async with asyncio.timeout_at(loop.time() + (end - time.time())):
            await frames.frame()  # hello
            n = 0
            while True:
                raw = await frames.frame()
                now = time.time()
                if not raw.startswith((b'{"type":"sample', b'{"type":"q')):
                    continue  # history, stats, status: not live samples
                for match in SEQ_RX.finditer(raw):
                    rx = float(match.group(2))
                    if not start <= rx <= end:
                        continue
                    seq = int(match.group(1))
                    received += 1
                    if seq > newest[0]:
                        newest = (seq, rx)
                    if oldest[0] < 0 or seq < oldest[0]:
                        oldest = (seq, rx)
                    n += 1
                    if n % 10 == 0:
                        latencies.append((now - rx) * 1000.0)
                if n % 10 == 1 and raw.startswith(b'{"type":"sample",'):
                    assert json.loads(raw)["seq"] == int(SEQ_RX.search(raw).group(1))
    except TimeoutError:
        pass
    finally:
        writer.close()
    out.append({"received": received, "newest_seq": newest[0], "newest_rx": newest[1],
                "oldest_seq": oldest[0], "oldest_rx": oldest[1]})


async def main(url: str, k: int, start: float, end: float) -> None:
    viewers: list[dict] = []
    latencies: list[float] = []
    results = await asyncio.gather(*(viewer(url, start, end, viewers, latencies) for _ in range(k)),
                                   return_exceptions=True)
    failed = [repr(r) for r in results if isinstance(r, BaseException)]
    print(json.dumps({"viewers": viewers, "latency_ms": latencies, "failed": len(failed), "errors": failed[:3]}))


if __name__ == "__main__":
    asyncio.run(main(sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])))
