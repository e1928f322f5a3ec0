"""Offline speed: `python -m gateway filter` on a 1-hour 400 Hz recording (1.44 M rows), CSV in and out
and MCAP in and out, with the default filter (vqf), each in a child process; beside it the anchor,
in this process and the same minute: the filter's own batch update on the same arrays, no files.
Prints seconds, the ratio and the machine's load (target, issue 21: <= 5 s). `others=True` adds
every other filter on the CSV."""

from __future__ import annotations

import os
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


def _filter(src: Path, dst: Path, name: str) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gateway", "filter", str(src), "-o", str(dst), "--filter", name],
                   cwd=ROOT, check=True, capture_output=True)
    return time.perf_counter() - t0


def _anchor(src: Path, name: str) -> float:
    import numpy as np

    from gateway.filters import make_filter
    from gateway.outputs.csv_recording import read_table

    table = read_table(src)
    t, a, g, m = (np.ascontiguousarray(table[:, 0]), np.ascontiguousarray(table[:, 1:4]),
                  np.ascontiguousarray(table[:, 4:7]), np.ascontiguousarray(table[:, 7:10]))
    f = make_filter(name)
    t0 = time.perf_counter()
    f.run_batch(t, g, a, m)
    return time.perf_counter() - t0


def run(seconds: float = 3600.0, others: bool = False, repeats: int = 2) -> list[dict]:
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "in.csv"
        rows = make_recording(src, seconds)
        mcap = Path(tmp) / "in.mcap"
        subprocess.run([sys.executable, "-m", "gateway", "export", str(src), "-o", str(mcap)], cwd=ROOT, check=True,
                       capture_output=True)
        load = os.getloadavg()[0]
        name = DEFAULT_FILTER
        anchors = [_anchor(src, name) for _ in range(repeats)]
        for label, inp, outp in (("CSV -> CSV", src, "q.csv"), ("MCAP -> MCAP", mcap, "q.mcap"),
                                 ("MCAP -> CSV", mcap, "q2.csv")):
            times = []
            for _ in range(repeats):
                (Path(tmp) / outp).unlink(missing_ok=True)
                times.append(_filter(inp, Path(tmp) / outp, name))
            out.append({"filter": f"{name} (default)", "files": label, "rows": rows,
                        "seconds (runs)": " ".join(f"{x:.2f}" for x in times),
                        "anchor: batch update on the arrays (s)": " ".join(f"{x:.2f}" for x in anchors),
                        "ratio (best)": round(min(times) / min(anchors), 1),
                        "samples_per_s": round(rows / min(times))})
        if others:
            for other in [f for f in FILTERS if f != DEFAULT_FILTER]:
                dst = Path(tmp) / f"{other}.csv"
                elapsed = _filter(src, dst, other)
                out.append({"filter": other, "files": "CSV -> CSV", "rows": rows, "seconds (runs)": f"{elapsed:.2f}",
                            "samples_per_s": round(rows / elapsed)})
        out.append({"load average (1 min) before / after": f"{load:.2f} / {os.getloadavg()[0]:.2f}",
                    "CPUs": os.cpu_count()})
    return out


if __name__ == "__main__":
    for row in run(float(sys.argv[1]) if len(sys.argv) > 1 else 3600.0, others="--all" in sys.argv):
        print(row)
