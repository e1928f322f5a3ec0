"""Offline speed: `python -m gateway filter` on a 1-hour 400 Hz recording (1.44 M rows), CSV or MCAP
in and out, with the default filter (vqf), each in a child process (wall, CPU and its own peak RSS:
measured_child.py); beside each run the anchor, in this process: the filter's own batch update on the
same arrays, no files. Prints seconds, the ratios and the machine's load (target,
issue 21: <= 5 s). `others=True` (`--all`) adds every other filter on the CSV.

    python -m benchmarks offline
    python -m benchmarks.bench_offline 3600 [--all]"""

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

from benchmarks.measured_child import ROOT, run_gateway


def make_recording(path: Path, seconds: float = 3600.0, rate_hz: float = 400.0) -> int:
    rows = 0
    with CsvRecorder(path) as rec:
        for s in Simulator("motion", rate_hz, seed=1).samples(seconds):
            rec.write(s, None)
            rows += 1
    return rows


def _filter(src: Path, dst: Path, name: str) -> dict:
    return run_gateway(["filter", str(src), "-o", str(dst), "--filter", name])


def _anchor(src: Path, name: str) -> dict:
    """The filter's batch update on the recording's arrays (read beforehand, not timed): wall and CPU s."""
    import numpy as np

    from gateway.filters import make_filter
    from gateway.outputs.recording_columns import read_columns

    cols = read_columns(src)
    t, a, g, m = (np.ascontiguousarray(cols.t_s), np.ascontiguousarray(cols.accel_mps2),
                  np.ascontiguousarray(cols.gyro_radps), np.ascontiguousarray(cols.mag_uT))
    f = make_filter(name)
    t0, c0 = time.perf_counter(), time.process_time()
    f.run_batch(t, g, a, m)
    return {"seconds": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}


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
        for label, inp, outp in (("CSV -> CSV", src, "q.csv"), ("CSV -> MCAP", src, "q1.mcap"),
                                 ("MCAP -> MCAP", mcap, "q.mcap"), ("MCAP -> CSV", mcap, "q2.csv")):
            runs, anchors = [], []
            for _ in range(repeats):  # (the anchor beside each run: the load moves within minutes)
                (Path(tmp) / outp).unlink(missing_ok=True)
                runs.append(_filter(inp, Path(tmp) / outp, name))
                anchors.append(_anchor(src, name))
            best, best_anchor = min(x["seconds"] for x in runs), min(x["seconds"] for x in anchors)
            out.append({"filter": f"{name} (default)", "files": label, "rows": rows,
                        "wall s (runs)": " ".join(f"{x['seconds']:.2f}" for x in runs),
                        "CPU s (runs)": " ".join(f"{x['cpu_s']:.2f}" for x in runs),
                        "peak RSS MiB": round(max(x["peak_rss_MiB"] for x in runs)),
                        "anchor: batch update on the arrays, wall s": " ".join(f"{x['seconds']:.2f}" for x in anchors),
                        "anchor CPU s": " ".join(f"{x['cpu_s']:.2f}" for x in anchors),
                        "ratio wall (best)": round(best / best_anchor, 1),
                        "ratio CPU (best)": round(min(x["cpu_s"] for x in runs) / min(x["cpu_s"] for x in anchors), 1),
                        "target <= 5 s wall": "met" if best <= 5.0 else "not met",
                        "load (1 min)": f"{os.getloadavg()[0]:.2f}",
                        "samples_per_s": round(rows / best)})
        if others:
            for other in [f for f in FILTERS if f != DEFAULT_FILTER]:
                dst = Path(tmp) / f"{other}.csv"
                measured = _filter(src, dst, other)
                out.append({"filter": other, "files": "CSV -> CSV", "rows": rows,
                            "wall s (runs)": f"{measured['seconds']:.2f}", "CPU s (runs)": f"{measured['cpu_s']:.2f}",
                            "samples_per_s": round(rows / measured["seconds"])})
        out.append({"load average (1 min) before / after": f"{load:.2f} / {os.getloadavg()[0]:.2f}",
                    "CPUs": os.cpu_count()})
    return out


if __name__ == "__main__":
    for row in run(float(sys.argv[1]) if len(sys.argv) > 1 else 3600.0, others="--all" in sys.argv):
        print(row)
