"""The MCAP read side on a 1-hour 400 Hz recording (1.44 M rows; our export of the simulator's motion
scenario): `gateway filter IN.mcap -o OUT.csv --filter vqf` and `gateway export IN.mcap -o OUT.csv`,
each in a child process (wall, CPU, its own peak RSS: measured_child.py), and `read_imu` of the whole
file in this process; beside them the anchor, in this process in the same run: VQF's batch update on
the same arrays, no files. Prints every run, the best's ratio to the anchor and the machine's load
(targets, issue 21: filter <= 5 s, MCAP -> CSV < 15 s).

    python -m benchmarks mcap-read
    python -m benchmarks.bench_mcap_read 3600 3     # seconds of recording, runs"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.bench_offline import _anchor, make_recording
from benchmarks.measured_child import ROOT, run_gateway


def _runs(label: str, measured: list[dict], anchor_s: float) -> dict:
    best = min(x["seconds"] for x in measured)
    return {f"{label}: wall s (runs)": " ".join(f"{x['seconds']:.2f}" for x in measured),
            f"{label}: CPU s (runs)": " ".join(f"{x['cpu_s']:.2f}" for x in measured),
            f"{label}: peak RSS MiB": round(max(x["peak_rss_MiB"] for x in measured)),
            f"{label}: best / anchor": round(best / anchor_s, 1)}


def run(seconds: float = 3600.0, runs: int = 3) -> dict:
    from gateway.outputs.mcap_reader import read_imu
    with tempfile.TemporaryDirectory() as tmp:
        src, mcap = Path(tmp) / "in.csv", Path(tmp) / "in.mcap"
        rows = make_recording(src, seconds)
        subprocess.run([sys.executable, "-m", "gateway", "export", str(src), "-o", str(mcap)], cwd=ROOT, check=True,
                       capture_output=True)
        out = {"rows": rows, "MCAP MiB": round(mcap.stat().st_size / 2**20, 1),
               "load average (1 min) before": round(os.getloadavg()[0], 2), "CPUs": os.cpu_count()}
        anchors = [_anchor(mcap, "vqf") for _ in range(runs)]
        anchor_s = min(x["seconds"] for x in anchors)
        out["anchor (vqf batch update on the arrays): wall s (runs)"] = " ".join(f"{x['seconds']:.2f}" for x in anchors)
        loads = []
        for _ in range(runs):
            t0, c0 = time.perf_counter(), time.process_time()
            read_imu(mcap)
            loads.append({"seconds": time.perf_counter() - t0, "cpu_s": time.process_time() - c0})
        out["read_imu (whole file, this process): wall s (runs)"] = " ".join(f"{x['seconds']:.2f}" for x in loads)
        out["read_imu: CPU s (runs)"] = " ".join(f"{x['cpu_s']:.2f}" for x in loads)
        filtered = []
        for _ in range(runs):
            (Path(tmp) / "q.csv").unlink(missing_ok=True)
            filtered.append(run_gateway(["filter", str(mcap), "-o", str(Path(tmp) / "q.csv"), "--filter", "vqf"]))
        out.update(_runs("filter MCAP -> CSV (vqf)", filtered, anchor_s))
        exported = []
        for _ in range(runs):
            (Path(tmp) / "e.csv").unlink(missing_ok=True)
            exported.append(run_gateway(["export", str(mcap), "-o", str(Path(tmp) / "e.csv")]))
        out.update(_runs("export MCAP -> CSV", exported, anchor_s))
        out["load average (1 min) after"] = round(os.getloadavg()[0], 2)
        return out


if __name__ == "__main__":
    for key, value in run(float(sys.argv[1]) if len(sys.argv) > 1 else 3600.0,
                          int(sys.argv[2]) if len(sys.argv) > 2 else 3).items():
        print(f"{key:56s} {value}")
