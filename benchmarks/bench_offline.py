"""Offline speed: `python -m gateway filter` on a 1-hour 400 Hz recording (1.44 M rows), with the
default filter and with each other one; prints seconds and samples/s (target: <= 10 s, default)."""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gateway.filters import DEFAULT_FILTER, FILTERS
from gateway.outputs.csv_recording import CsvRecorder
from gateway.sources.simulator import Simulator

ROOT = Path(__file__).resolve().parents[1]


def make_recording(path: Path, seconds: float = 3600.0, rate_hz: float = 400.0) -> int:
    rows = 0
    with CsvRecorder(path) as rec:
        for s in Simulator("motion", rate_hz, seed=1).samples(seconds):
            rec.write(s, None)
            rows += 1
    return rows


def run(seconds: float = 3600.0, filters=None) -> list[dict]:
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "in.csv"
        rows = make_recording(src, seconds)
        for name in filters or [DEFAULT_FILTER] + [f for f in FILTERS if f != DEFAULT_FILTER]:
            dst = Path(tmp) / f"{name}.csv"
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "gateway", "filter", str(src), "-o", str(dst), "--filter", name],
                           cwd=ROOT, check=True, capture_output=True)
            elapsed = time.perf_counter() - t0
            out.append({"filter": name + (" (default)" if name == DEFAULT_FILTER else ""), "rows": rows,
                        "seconds": round(elapsed, 2), "samples_per_s": round(rows / elapsed)})
    return out


if __name__ == "__main__":
    for row in run(float(sys.argv[1]) if len(sys.argv) > 1 else 3600.0):
        print(row)
