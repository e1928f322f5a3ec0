"""Replay of a 1-hour 400 Hz recording (1.44 M rows, a dashboard recording: sensor values and the
filter's orientation), CSV and the same as MCAP: the load and the seek.

Load, each in a fresh child (so its peak RSS is its own: VmHWM, read by the child): seconds from
`ReplaySource(FILE)` (the imports done) to the first sample the replay plays (the rows play while
the rest loads), to the whole recording loaded (from then on, seeks), and the child's peak RSS. Targets (issue 21): <= 2 s to
the first sample, <= 300 MiB. Beside them, the anchors in a child of their own in the same minute:
the file read whole (raw bytes), numpy's own parser on the CSV's columns (np.loadtxt, the C reader),
and for the MCAP its chunks read and decompressed (zstd) without decoding a message; and the ratio.
The stream while it loads: `python -m gateway --source replay:FILE` and one viewer, the samples it
gets each second until the timeline's end arrives (the whole loaded), which must stay at the rate.
Seek: the `replay_control` seek handler's whole work (filter state at the cursor from the nearest kept
state, the position moved) for the default filter and the complementary one, with the background
pass and a seek before any state is kept. The machine's load average is printed before and after.

    python -m benchmarks seek               # the hour, 3 runs of each load
    python -m benchmarks.bench_seek 600 2   # seconds of recording, runs"""

from __future__ import annotations

import asyncio
import inspect
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.measured_child import ROOT
from gateway.assemble import assemble_stream
from gateway.filters import DEFAULT_FILTER
from gateway.serve import wire
from gateway.stream import Stream
from gateway.sources.replay import ReplaySource

SEEKS = 15


def _seek_ms(gateway: Stream, t_s: float) -> float:
    async def seek() -> tuple[float, dict]:
        started = time.perf_counter()
        reply = gateway.controls["replay_control"]({"type": "replay_control", "action": "seek", "t_s": t_s})
        if inspect.isawaitable(reply):  # (the seek computes the filter state in a worker thread)
            reply = await reply
        return (time.perf_counter() - started) * 1000, reply

    elapsed, reply = asyncio.run(seek())
    if reply["type"] != "ack":
        raise RuntimeError(f"seek refused: {reply}")
    return elapsed


def _one_filter(path: Path, name: str, end_s: float, seed: int = 7) -> dict:
    source = ReplaySource(str(path))
    started = time.perf_counter()
    source.load()
    load_s = time.perf_counter() - started
    gateway = assemble_stream(source, filter_name=name)
    control = gateway.feature("replay_control")
    control.ensure_checkpoints(source)  # (no event loop yet: no background pass; it is run below)
    first_ms = _seek_ms(gateway, end_s * 0.99)  # nothing kept yet: from the start
    started = time.perf_counter()
    control.checkpoints.build()  # the background pass (run here, in the foreground)
    pass_s = time.perf_counter() - started
    rng = random.Random(seed)
    targets = [rng.uniform(0, end_s) for _ in range(SEEKS)]
    latencies = [_seek_ms(gateway, t) for t in targets]
    # the anchor: the filter state alone at the same rows (what a seek cost before it sent the 10 s
    # before the cursor as a `history`), and that history's JSON (written once per viewer subscription)
    anchor = []
    for t in targets:
        started = time.perf_counter()
        control.checkpoints.filters_before(source.index_at(t))
        anchor.append((time.perf_counter() - started) * 1000)
    started = time.perf_counter()
    text = wire.dumps(wire.history(list(gateway.history)))
    json_ms = (time.perf_counter() - started) * 1000
    return {
        f"{name}: load the recording whole (s, in this process)": round(load_s, 2),
        f"{name}: seek before any kept state (ms)": round(first_ms, 1),
        f"{name}: background pass, kept states (s)": round(pass_s, 2),
        f"{name}: kept states": len(control.checkpoints.kept),
        f"{name}: seek median (ms, {SEEKS} random)": round(statistics.median(latencies), 1),
        f"{name}: seek worst (ms)": round(max(latencies), 1),
        f"{name}: anchor, the filter state alone (ms, median)": round(statistics.median(anchor), 2),
        f"{name}: seek / anchor (medians)": round(statistics.median(latencies) / max(statistics.median(anchor), 1e-6), 1),
        f"{name}: the seek's history, JSON": f"{json_ms:.1f} ms, {len(text):,} bytes",
    }


_PEAK = """
def peak_mib():
    try:
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith("VmHWM:")) / 1024
    except (OSError, StopIteration):
        import resource, sys
        kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return kib / 1024 / (1024 if sys.platform == "darwin" else 1)
"""

LOAD_CHILD = _PEAK + """
import asyncio, sys, time
from gateway.sample import ImuSample
from gateway.sources.replay import ReplaySource
started = time.perf_counter()  # (after the imports, as the anchors' times)

async def main():
    source = ReplaySource(sys.argv[1])
    first = None
    async for event in source.events():
        if isinstance(event, ImuSample) and first is None:
            first = time.perf_counter() - started
        if source.arrays is not None and first is not None:
            break
    whole = time.perf_counter() - started
    print(first, whole, peak_mib(), len(source.arrays), source.rejected)

asyncio.run(main())
"""

ANCHOR_CHILD = _PEAK + """
import struct, sys, time
import numpy as np
path = sys.argv[1]
started = time.perf_counter()
with open(path, "rb") as f:
    data = f.read()
raw_s = time.perf_counter() - started
started = time.perf_counter()
if path.endswith(".csv"):
    del data
    width = len(open(path).readline().split(","))
    table = np.loadtxt(path, delimiter=",", skiprows=1, usecols=range(width))
    rows = len(table)
else:  # every chunk's records decompressed (the floor of any reader), nothing decoded
    import zstandard
    pos, rows = 8, 0
    while pos + 9 <= len(data):
        op, length = struct.unpack_from("<BQ", data, pos)
        if op == 6:
            body = memoryview(data)[pos + 9:pos + 9 + length]
            (clen,) = struct.unpack_from("<I", body, 28)
            size = struct.unpack_from("<Q", body, 16)[0]
            rows += len(zstandard.ZstdDecompressor().decompress(body[40 + clen:], max_output_size=size))
        pos += 9 + length
parse_s = time.perf_counter() - started
print(raw_s, parse_s, peak_mib(), rows)
"""


def _child(script: str, path: Path) -> list[float]:
    out = subprocess.run([sys.executable, "-c", script, str(path)], capture_output=True, text=True, check=True,
                         cwd=ROOT).stdout.split()
    return [float(v) for v in out]


def _spread(values: list[float], digits: int = 2) -> str:
    """median (min-max) of the runs"""
    return f"{statistics.median(values):.{digits}f} ({min(values):.{digits}f}-{max(values):.{digits}f})"


def load_figures(path: Path, runs: int = 3) -> dict:
    """Opening and loading a recording for replay in fresh children (see the module docstring), and
    the anchors' child, alternated run by run (the same minute's load for both)."""
    ours, anchors, loads = [], [], []
    for _ in range(runs):
        loads.append(os.getloadavg()[0])
        ours.append(_child(LOAD_CHILD, path))
        anchors.append(_child(ANCHOR_CHILD, path))
    base = _child(_PEAK + "import gateway.sources.replay; print(peak_mib())", path)[0]
    first, whole, peak = ([r[i] for r in ours] for i in range(3))
    raw, parse = [a[0] for a in anchors], [a[1] for a in anchors]
    kind = path.suffix[1:].upper()
    anchor = "np.loadtxt of its columns" if kind == "CSV" else "its chunks read and decompressed, no decoding"
    ratio = [w / (r + p) for w, r, p in zip(whole, raw, parse)]
    return {
        f"{kind}: load average (1 min) during": " ".join(f"{v:.1f}" for v in loads),
        f"{kind}: to the first sample (s, median (min-max) of {runs})": _spread(first),
        f"{kind}: to the whole loaded (s)": _spread(whole),
        f"{kind}: peak RSS (MiB; the imports alone: {base:.0f})": _spread(peak, 0),
        f"{kind}: rows, rejected": f"{int(ours[0][3]):,}, {int(ours[0][4])}",
        f"{kind}: anchor: the file read whole (s)": _spread(raw),
        f"{kind}: anchor: {anchor} (s)": _spread(parse),
        f"{kind}: whole load / (read + anchor), ratio": _spread(ratio),
    }


def stream_figures(path: Path, seconds_after: float = 1.0) -> dict:
    """`python -m gateway --source replay:FILE` and one viewer: the samples it gets each second while the
    recording loads (the stream must not stop: 400/s for a 400 Hz file), and when the timeline's end
    arrives (the whole loaded: seeks from then on), counted from the gateway's first line."""
    import json

    from websockets.sync.client import connect

    from benchmarks.gateway_process import start_gateway

    started = time.perf_counter()
    proc, url = start_gateway(["--source", f"replay:{path}"])
    try:
        per_s: dict[int, int] = {}
        first = loaded = None
        with connect(url.replace("http://", "ws://") + "/ws", max_size=None) as ws:
            while loaded is None or time.perf_counter() - started < loaded + seconds_after:
                m = json.loads(ws.recv(timeout=30))
                now = time.perf_counter() - started
                n = 1 if m["type"] == "sample" else len(m["samples"]) if m["type"] == "samples" else 0
                if n:
                    first = now if first is None else first
                    per_s[int(now)] = per_s.get(int(now), 0) + n
                if m["type"] == "timeline" and m.get("end_s") is not None and loaded is None:
                    loaded = now
    finally:
        proc.terminate()
        proc.wait(10)
    whole = [v for k, v in sorted(per_s.items()) if first is not None and int(first) < k < int(loaded)]
    kind = path.suffix[1:].upper()
    return {f"{kind} in a gateway: first sample at a viewer, whole loaded (s from the start)":
            f"{first:.2f}, {loaded:.2f}",
            f"{kind} in a gateway: samples/s at the viewer while loading (whole seconds)":
            " ".join(str(v) for v in whole) or "(loaded within a second)"}


def run(seconds: float = 3600.0, runs: int = 3, filters=(DEFAULT_FILTER, "complementary")) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "hour.csv"
        # made in a child (a dashboard recording: the default filter's orientation in its q columns)
        rows = int(subprocess.run([sys.executable, "-c", "import sys, pathlib; from benchmarks.bench_export import "
                                   "make_fused_recording as m; print(m(pathlib.Path(sys.argv[1]), float(sys.argv[2])))",
                                   str(path), str(seconds)], cwd=ROOT, check=True, capture_output=True,
                                  text=True).stdout.split()[-1])
        mcap = Path(tmp) / "hour.mcap"
        subprocess.run([sys.executable, "-m", "gateway", "export", str(path), "-o", str(mcap)], check=True,
                       capture_output=True, cwd=ROOT)
        out = {"rows": rows, "CSV size (MiB)": round(path.stat().st_size / 2**20, 1),
               "MCAP size (MiB)": round(mcap.stat().st_size / 2**20, 1),
               "load average (1 min) before": round(os.getloadavg()[0], 2), "CPUs": os.cpu_count()}
        out.update(load_figures(path, runs))
        out.update(load_figures(mcap, runs))
        out.update(stream_figures(path))
        out.update(stream_figures(mcap))
        for name in filters:
            out.update(_one_filter(path, name, seconds))
        out["load average (1 min) after"] = round(os.getloadavg()[0], 2)
        return out


if __name__ == "__main__":
    for key, value in run(float(sys.argv[1]) if len(sys.argv) > 1 else 3600.0,
                          int(sys.argv[2]) if len(sys.argv) > 2 else 3).items():
        print(f"{key:48s} {value}")
