"""Seek latency of a replay on a 1-hour 400 Hz recording (1.44 M rows): the `replay_control` seek
handler's whole work (filter state at the cursor from the nearest kept state, the position moved),
and the load of the recording for replay (CSV and the same as MCAP: time to the first sample, peak RSS
of a child doing only that; targets <= 2 s and <= 300 MiB),
for the default filter and the complementary one; with the load, the background pass, and a seek
before any state is kept (from the start). Prints the machine's load average with the figures."""

from __future__ import annotations

import os
import random
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.bench_offline import make_recording
from gateway.assemble import assemble_stream
from gateway.filters import DEFAULT_FILTER
from gateway.stream import Stream
from gateway.sources.replay import ReplaySource

SEEKS = 15


def _seek_ms(gateway: Stream, t_s: float) -> float:
    started = time.perf_counter()
    reply = gateway.controls["replay_control"]({"type": "replay_control", "action": "seek", "t_s": t_s})
    elapsed = (time.perf_counter() - started) * 1000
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
    first_ms = _seek_ms(gateway, end_s * 0.99)  # nothing kept yet: from the start
    started = time.perf_counter()
    control.checkpoints.build()  # the background pass (run here, in the foreground)
    pass_s = time.perf_counter() - started
    rng = random.Random(seed)
    latencies = [_seek_ms(gateway, rng.uniform(0, end_s)) for _ in range(SEEKS)]
    return {
        f"{name}: load the recording (s)": round(load_s, 2),
        f"{name}: seek before any kept state (ms)": round(first_ms, 1),
        f"{name}: background pass, kept states (s)": round(pass_s, 2),
        f"{name}: kept states": len(control.checkpoints.kept),
        f"{name}: seek median (ms, {SEEKS} random)": round(statistics.median(latencies), 1),
        f"{name}: seek worst (ms)": round(max(latencies), 1),
    }


LOAD_CHILD = """
import resource, sys, time
from gateway.sources.replay import ReplaySource
started = time.perf_counter()
source = ReplaySource(sys.argv[1])
arrays = source.load()
sample = arrays.sample(0)
print(time.perf_counter() - started, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, len(arrays))
"""


def load_figures(path: Path, runs: int = 3) -> dict:
    """Opening and loading a recording for replay in a fresh child (its own peak RSS): seconds until
    its first sample can play, and the child's peak RSS (baseline: the same child loading nothing)."""
    times, peaks = [], []
    for _ in range(runs):
        out = subprocess.run([sys.executable, "-c", LOAD_CHILD, str(path)], capture_output=True, text=True,
                             check=True).stdout.split()
        times.append(float(out[0]))
        peaks.append(float(out[1]))
    base = subprocess.run([sys.executable, "-c", "import resource, gateway.sources.replay; print(resource."
                           "getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)"], capture_output=True, text=True,
                          check=True).stdout
    kind = path.suffix[1:].upper()
    return {f"{kind}: load to first sample (s, {runs} runs)": " ".join(f"{t:.2f}" for t in times),
            f"{kind}: peak RSS (MiB; the interpreter and imports alone: {float(base):.0f})": round(max(peaks), 1)}


def run(seconds: float = 3600.0, filters=(DEFAULT_FILTER, "complementary")) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "hour.csv"
        rows = make_recording(path, seconds)
        mcap = Path(tmp) / "hour.mcap"
        subprocess.run([sys.executable, "-m", "gateway", "export", str(path), "-o", str(mcap)], check=True,
                       capture_output=True)
        out = {"rows": rows, "CSV size (MiB)": round(path.stat().st_size / 2**20, 1),
               "MCAP size (MiB)": round(mcap.stat().st_size / 2**20, 1),
               "load average (1 min) before": round(os.getloadavg()[0], 2), "CPUs": os.cpu_count()}
        out.update(load_figures(path))
        out.update(load_figures(mcap))
        for name in filters:
            out.update(_one_filter(path, name, seconds))
        out["peak RSS (MiB)"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
        out["load average (1 min) after"] = round(os.getloadavg()[0], 2)
        return out


if __name__ == "__main__":
    for key, value in run(float(sys.argv[1]) if len(sys.argv) > 1 else 3600.0).items():
        print(f"{key:48s} {value}")
