"""One load-generating process: K WebSocket viewers for D seconds; prints a JSON summary.

    python -m benchmarks.fanout_client URL K DURATION_S [WARMUP_S]

The harness must cost less than what it measures: each viewer does the opening handshake with
websockets' sans-I/O client protocol and then reads the server's (unmasked, unfragmented) text
frames straight off an asyncio stream, parsing one message in ten fully for the latency sample
(receive time minus the gateway's `rx` stamp; same machine, same clock) and only the `seq`
of the others. Latency samples start after WARMUP_S (default 2 s): the steady state, not the storm
of connections opening.
"""

from __future__ import annotations

import asyncio
import json
import struct
import sys
import time
from urllib.parse import urlsplit

from websockets.client import ClientProtocol
from websockets.uri import parse_uri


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
        buffered = data
    if protocol.handshake_exc is not None:
        raise protocol.handshake_exc
    # bytes after the HTTP response are the first frames
    rest = buffered[buffered.find(b"\r\n\r\n") + 4:] if b"\r\n\r\n" in buffered else b""
    return reader, writer, rest


async def read_frame(reader: asyncio.StreamReader, pending: bytearray) -> bytes:
    async def need(n: int) -> None:
        while len(pending) < n:
            chunk = await reader.read(65536)
            if not chunk:
                raise ConnectionError("closed")
            pending.extend(chunk)
    await need(2)
    length = pending[1] & 0x7F
    header = 2
    if length == 126:
        await need(4)
        length, header = struct.unpack_from("!H", pending, 2)[0], 4
    elif length == 127:
        await need(10)
        length, header = struct.unpack_from("!Q", pending, 2)[0], 10
    await need(header + length)
    payload = bytes(pending[header:header + length])
    del pending[:header + length]
    return payload


async def viewer(url: str, duration_s: float, stats: dict, measure_from: float) -> None:
    reader, writer, rest = await open_viewer(url)
    pending = bytearray(rest)
    try:
        await read_frame(reader, pending)  # hello
        end = time.time() + duration_s
        first = last = None
        received = 0
        while time.time() < end:
            try:
                raw = await asyncio.wait_for(read_frame(reader, pending), timeout=max(0.01, end - time.time()))
            except asyncio.TimeoutError:
                break
            now = time.time()
            if raw.startswith(b'{"type":"sample",'):
                i = raw.find(b'"seq":') + 6
                seq = int(raw[i:raw.find(b",", i)])
                batch = [json.loads(raw)] if seq % 10 == 0 else [{"seq": seq}]
            elif raw.startswith(b'{"type":"samples",'):
                batch = json.loads(raw)["samples"]
            else:
                batch = []  # history, stats, status
            for s in batch:
                if first is None:
                    first = s["seq"]
                last = s["seq"]
                received += 1
                if "rx" in s and s["seq"] % 10 == 0 and now >= measure_from:
                    stats["latency_ms"].append((now - s["rx"]) * 1000.0)
        if first is not None:
            stats["expected"] += last - first + 1
            stats["received"] += received
    finally:
        writer.close()


async def main(url: str, k: int, duration_s: float, warmup_s: float) -> None:
    stats = {"latency_ms": [], "expected": 0, "received": 0, "failed": 0}
    measure_from = time.time() + warmup_s
    results = await asyncio.gather(*(viewer(url, duration_s, stats, measure_from) for _ in range(k)),
                                   return_exceptions=True)
    stats["failed"] = sum(1 for r in results if isinstance(r, BaseException))
    print(json.dumps(stats))


if __name__ == "__main__":
    asyncio.run(main(sys.argv[1], int(sys.argv[2]), float(sys.argv[3]),
                     float(sys.argv[4]) if len(sys.argv) > 4 else 2.0))
