"""Memory under viewer churn (issue 24, finding 6): the gateway's RSS while viewers come and go.

A gateway process of its own (`python -m gateway --source sim:motion@100`, its GC settings as
shipped: frozen start, rare collections) and, in this process, CONCURRENT viewers that each connect,
read for a random while and leave: most close normally, some reset (RST), some never read a byte
and are cut. For --duration seconds (default 600). Prints the gateway's RSS at the start (after a
warm-up round of churn), after its first full collection (`connections.collections` in /healthz),
and at the end, with its descriptors and threads, the connections made, and the machine's load
(os.getloadavg) before and after. Target: end - start < 10 MB. --baseline-tree measures another
checkout the same way (the anchor: the same churn on the gateway before the fix), with the ratio.

    python -m benchmarks.bench_churn [--duration 600] [--baseline-tree PATH]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import socket
import struct
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

from websockets.asyncio.client import connect

from benchmarks import gateway_process
from benchmarks.machine import proc_rss_kib

ROOT = Path(__file__).resolve().parents[1]
CONCURRENT = 24
WARM_UP_S = 20.0
TARGET_MB = 10.0


def start_gateway(tree: Path) -> tuple[subprocess.Popen, str]:
    return gateway_process.start_gateway(["--source", "sim:motion@100", "--max-viewers", "500"], tree)


def collections_of(http_url: str) -> int | None:
    with urllib.request.urlopen(http_url + "/healthz", timeout=10) as response:
        return json.loads(response.read()).get("connections", {}).get("collections")


def descriptors(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/fd"))


def threads(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/task"))


class Churn:
    def __init__(self, ws_url: str, seed: int = 5) -> None:
        self.ws_url = ws_url
        self.rng = random.Random(seed)
        self.counts = {"closed": 0, "reset": 0, "silent": 0, "failed": 0}

    async def one(self) -> None:
        kind = self.rng.choices(("closed", "reset", "silent"), (0.7, 0.2, 0.1))[0]
        stay_s = self.rng.uniform(0.05, 3.0)
        try:
            if kind == "silent":  # a TCP connection that sends its upgrade and never reads
                reader, writer = await asyncio.open_connection(*self._host_port())
                writer.write(b"GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                             b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n")
                await asyncio.sleep(stay_s)
                sock = writer.get_extra_info("socket")
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
                writer.transport.abort()
            else:
                async with connect(self.ws_url, max_size=None) as ws:
                    end = time.monotonic() + stay_s
                    async with asyncio.timeout(stay_s + 10):
                        while time.monotonic() < end:
                            await ws.recv()
                    if kind == "reset":
                        ws.transport.get_extra_info("socket").setsockopt(
                            socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
                        ws.transport.abort()
            self.counts[kind] += 1
        except (OSError, TimeoutError, Exception):  # noqa: BLE001 - a refused or cut one still counts
            self.counts["failed"] += 1

    def _host_port(self) -> tuple[str, int]:
        rest = self.ws_url.split("://", 1)[1].split("/", 1)[0]
        host, port = rest.rsplit(":", 1)
        return host, int(port)

    async def run(self, seconds: float) -> None:
        end = time.monotonic() + seconds

        async def worker() -> None:
            while time.monotonic() < end:
                await self.one()

        await asyncio.gather(*(worker() for _ in range(CONCURRENT)))


def measure(tree: Path, duration_s: float) -> dict:
    proc, http_url = start_gateway(tree)
    ws_url = http_url.replace("http://", "ws://") + "/ws"
    try:
        churn = Churn(ws_url)
        asyncio.run(churn.run(WARM_UP_S))  # lazy imports, first buffers: then the start
        time.sleep(2.0)
        start_kib, start_fds, start_threads = proc_rss_kib(proc.pid), descriptors(proc.pid), threads(proc.pid)
        first = collections_of(http_url)
        after_collection_kib = None

        async def churn_and_watch() -> None:
            nonlocal after_collection_kib
            task = asyncio.ensure_future(churn.run(duration_s))
            while not task.done():
                await asyncio.sleep(1.0)
                now = await asyncio.to_thread(collections_of, http_url)
                if after_collection_kib is None and first is not None and now is not None and now > first:
                    after_collection_kib = proc_rss_kib(proc.pid)
            await task

        before = dict(churn.counts)
        asyncio.run(churn_and_watch())
        time.sleep(2.0)
        end_kib = proc_rss_kib(proc.pid)
        return {"start_mb": start_kib / 1024, "after_collection_mb": None if after_collection_kib is None
                else after_collection_kib / 1024, "end_mb": end_kib / 1024,
                "connections": sum(churn.counts.values()) - sum(before.values()),
                "counts": {k: v - before[k] for k, v in churn.counts.items()},
                "collections": (collections_of(http_url) or 0) - (first or 0) if first is not None else None,
                "fds": (start_fds, descriptors(proc.pid)), "threads": (start_threads, threads(proc.pid))}
    finally:
        proc.terminate()
        proc.wait(10)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_churn", description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=600.0, help="seconds of churn (default 600)")
    parser.add_argument("--baseline-tree", type=Path, help="another checkout, measured the same way")
    args = parser.parse_args(argv)
    load_before = os.getloadavg()
    trees = [("this tree", ROOT)] + ([("baseline", args.baseline_tree.resolve())] if args.baseline_tree else [])
    growth = {}
    for name, tree in trees:
        r = measure(tree, args.duration)
        growth[name] = r["end_mb"] - r["start_mb"]
        after = "no collection" if r["after_collection_mb"] is None else f"{r['after_collection_mb']:.1f} MB"
        print(f"{name:10s} {args.duration:g} s of churn, {r['connections']} connections {r['counts']}: RSS start "
              f"{r['start_mb']:.1f} MB, after a collection {after}, end {r['end_mb']:.1f} MB "
              f"(end - start {growth[name]:+.1f} MB; target < {TARGET_MB:g}: "
              f"{'met' if growth[name] < TARGET_MB else 'NOT met'}); collections {r['collections']}; "
              f"fds {r['fds'][0]} -> {r['fds'][1]}, threads {r['threads'][0]} -> {r['threads'][1]}")
    if len(growth) == 2:
        print(f"growth this tree / baseline: {growth['this tree'] / growth['baseline']:.2f}"
              if growth["baseline"] > 0 else "baseline did not grow")
    load_after = os.getloadavg()
    print(f"load average (1, 5, 15 min) before {tuple(round(x, 2) for x in load_before)}, "
          f"after {tuple(round(x, 2) for x in load_after)}; CPUs {os.cpu_count()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
