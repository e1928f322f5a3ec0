"""The stream's longest gap for a viewer when the filter is switched during a replay (issue 24, 2).

A 30-minute 400 Hz recording plays in a gateway process of its own (`python -m gateway --source
replay:FILE`); a WebSocket viewer in this process seeks to 20 min, waits for the default filter's
background pass to end, then measures the arrival of sample messages over two windows:
- the anchor: WINDOW_S while nothing changes (the stream's own longest gap on this machine now);
- the switch: from `set_filter fusion` until the new pass is done (its `replay_curves`), then
  WINDOW_S more (the resync after the pass).
Prints the longest gap of each, their ratio, the ack's time, the pass's time, and the machine's load
before and after (os.getloadavg) with the CPU count. Target: the switch window's longest gap under
100 ms.

    python -m benchmarks.bench_replay_switch [--minutes 30] [--at-min 20] [--filter fusion]
                                             [--baseline-tree PATH]   (another checkout, same run)
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from websockets.asyncio.client import connect

from benchmarks import gateway_process
from benchmarks.bench_offline import make_recording

ROOT = Path(__file__).resolve().parents[1]
WINDOW_S = 5.0
RATE_HZ = 400.0
TARGET_MS = 100.0


def start_gateway(tree: Path, recording: Path) -> tuple[subprocess.Popen, str]:
    proc, url = gateway_process.start_gateway(["--source", f"replay:{recording}"], tree)
    return proc, url.replace("http://", "ws://") + "/ws"


def _has_samples(message: dict) -> bool:
    return message["type"] == "sample" or (message["type"] == "samples" and bool(message["samples"]))


def _longest_gap_ms(arrivals: list[float]) -> float:
    return max((b - a for a, b in zip(arrivals, arrivals[1:])), default=float("nan")) * 1000


def _longest_gap_at_s(arrivals: list[float], since: float) -> float:
    """When the longest gap began, s after `since`."""
    gaps = [(b - a, a) for a, b in zip(arrivals, arrivals[1:])]
    return max(gaps)[1] - since if gaps else float("nan")


async def measure(url: str, at_s: float, new_filter: str) -> dict:
    async with connect(url, max_size=None) as ws:
        async def next_message() -> tuple[float, dict]:
            text = await asyncio.wait_for(ws.recv(), 120)
            return time.perf_counter(), json.loads(text)

        async def until(predicate) -> None:
            while True:
                _, m = await next_message()
                if predicate(m):
                    return

        await until(lambda m: m["type"] == "timeline" and m.get("end_s") is not None)
        await ws.send(json.dumps({"type": "replay_control", "action": "seek", "t_s": at_s}))
        await until(lambda m: m["type"] == "ack")
        started = time.perf_counter()
        await until(lambda m: m["type"] == "timeline" and m.get("filters_progress", None) is None
                    and time.perf_counter() - started > 0.5)
        # the anchor: nothing changes
        anchor: list[float] = []
        end = time.perf_counter() + WINDOW_S
        while time.perf_counter() < end:
            t, m = await next_message()
            if _has_samples(m):
                anchor.append(t)
        # the switch
        arrivals: list[float] = []
        sent = time.perf_counter()
        await ws.send(json.dumps({"type": "set_filter", "name": new_filter}))
        ack_ms = pass_s = None
        end = None
        while end is None or time.perf_counter() < end:
            t, m = await next_message()
            if _has_samples(m):
                arrivals.append(t)
            elif m["type"] == "ack" and ack_ms is None:
                ack_ms = (t - sent) * 1000
            elif m["type"] == "replay_curves" and m["filter"] == new_filter and pass_s is None:
                pass_s = t - sent  # the new pass is done (its curves)
                end = t + WINDOW_S  # the resync after it, and then some
            if end is None and t - sent > 300:
                raise RuntimeError("the new filter's pass did not end within 300 s")
        return {"anchor_gap_ms": _longest_gap_ms(anchor), "switch_gap_ms": _longest_gap_ms(arrivals),
                "ack_ms": ack_ms, "pass_s": pass_s, "samples_in_switch_window": len(arrivals),
                "gap_at_s": _longest_gap_at_s(arrivals, sent)}


def run_tree(tree: Path, recording: Path, at_s: float, new_filter: str) -> dict:
    proc, url = start_gateway(tree, recording)
    try:
        return asyncio.run(measure(url, at_s, new_filter))
    finally:
        proc.terminate()
        proc.wait(10)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_replay_switch", description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=30.0, help="the recording's length (default 30)")
    parser.add_argument("--at-min", type=float, default=20.0, help="where the switch happens (default 20)")
    parser.add_argument("--filter", default="fusion", help="the filter switched to (default fusion)")
    parser.add_argument("--baseline-tree", type=Path, help="another checkout to measure the same way")
    args = parser.parse_args(argv)
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        recording = Path(tmp) / "replay.csv"
        t0 = time.perf_counter()
        rows = make_recording(recording, args.minutes * 60, RATE_HZ)
        print(f"recording: {rows} rows ({args.minutes:g} min at {RATE_HZ:g} Hz) in {time.perf_counter() - t0:.1f} s")
        trees = [("this tree", ROOT)] + ([("baseline", args.baseline_tree.resolve())] if args.baseline_tree else [])
        results = {}
        for name, tree in trees:
            results[name] = r = run_tree(tree, recording, args.at_min * 60, args.filter)
            print(f"{name:10s} switch to {args.filter} at {args.at_min:g} min: longest gap {r['switch_gap_ms']:.1f} ms "
                  f"at {r['gap_at_s']:.1f} s (anchor, nothing switched: {r['anchor_gap_ms']:.1f} ms; ratio "
                  f"{r['switch_gap_ms'] / r['anchor_gap_ms']:.2f}); ack {r['ack_ms']:.1f} ms; pass {r['pass_s']:.1f} s; "
                  f"{r['samples_in_switch_window']} sample messages; target < {TARGET_MS:g} ms: "
                  f"{'met' if r['switch_gap_ms'] < TARGET_MS else 'NOT met'}")
        if len(results) == 2:
            print(f"this tree / baseline longest gap: {results['this tree']['switch_gap_ms'] / results['baseline']['switch_gap_ms']:.3f}")
    load_after = os.getloadavg()
    print(f"load average (1, 5, 15 min) before {tuple(round(x, 2) for x in load_before)}, "
          f"after {tuple(round(x, 2) for x in load_after)}; CPUs {os.cpu_count()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
