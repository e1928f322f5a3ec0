"""One load-generating process: K WebSocket viewers for D seconds; prints a JSON summary.

    python -m benchmarks.fanout_client URL K DURATION_S
Latency is the receive time minus the gateway's `rx` stamp (same machine, same clock).
"""

from __future__ import annotations

import asyncio
import json
import sys
import time

from websockets.asyncio.client import connect


async def viewer(url: str, duration_s: float, stats: dict) -> None:
    async with connect(url, compression=None, max_size=2**22) as ws:
        await ws.recv()  # hello
        end = time.time() + duration_s
        first = last = None
        received = 0
        while time.time() < end:
            try:
                raw = await asyncio.wait_for(ws.recv(), timeout=max(0.01, end - time.time()))
            except asyncio.TimeoutError:
                break
            now = time.time()
            if raw.startswith('{"type":"sample",'):
                # the harness must not be the bottleneck: read seq without parsing, parse 1 in 10
                i = raw.find('"seq":') + 6
                seq = int(raw[i:raw.find(",", i)])
                batch = [json.loads(raw)] if seq % 10 == 0 else [{"seq": seq}]
            else:
                m = json.loads(raw)
                batch = m["samples"] if m["type"] == "samples" else []
            for s in batch:
                if first is None:
                    first = s["seq"]
                last = s["seq"]
                received += 1
                if "rx" in s and s["seq"] % 10 == 0:  # sample the latency
                    stats["latency_ms"].append((now - s["rx"]) * 1000.0)
        if first is not None:
            stats["expected"] += last - first + 1
            stats["received"] += received


async def main(url: str, k: int, duration_s: float) -> None:
    stats = {"latency_ms": [], "expected": 0, "received": 0, "failed": 0}
    results = await asyncio.gather(*(viewer(url, duration_s, stats) for _ in range(k)), return_exceptions=True)
    stats["failed"] = sum(1 for r in results if isinstance(r, BaseException))
    print(json.dumps(stats))


if __name__ == "__main__":
    asyncio.run(main(sys.argv[1], int(sys.argv[2]), float(sys.argv[3])))
