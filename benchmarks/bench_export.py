"""`python -m gateway export` on a 1-hour 400 Hz recording (1.44 M rows): CSV -> MCAP and back.
Each direction runs in its own child process, so its time and peak memory (ru_maxrss) are its own."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.bench_offline import make_recording

ROOT = Path(__file__).resolve().parents[1]


def _export(src: Path, dst: Path) -> dict:
    """Runs one export in a child; its wall time, peak RSS and the output size."""
    started = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "gateway.cli.export", str(src), "-o", str(dst)], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    elapsed = time.perf_counter() - started
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode().strip()
    proc.stderr.close()
    if proc.returncode != 0:
        raise RuntimeError(f"export {src.name} -> {dst.name} failed: {err}")
    return {"seconds": round(elapsed, 1), "peak_rss_MiB": round(usage.ru_maxrss / 1024, 1),
            "output_MiB": round(dst.stat().st_size / 2**20, 1), "log": err.splitlines()[-1]}


def run(seconds: float = 3600.0) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        csv_in, mcap, csv_back = Path(tmp) / "in.csv", Path(tmp) / "out.mcap", Path(tmp) / "back.csv"
        rows = make_recording(csv_in, seconds)
        to_mcap = _export(csv_in, mcap)
        to_csv = _export(mcap, csv_back)
        return {
            "rows": rows,
            "CSV size (MiB)": round(csv_in.stat().st_size / 2**20, 1),
            "CSV -> MCAP (s)": to_mcap["seconds"],
            "CSV -> MCAP rows/s": round(rows / to_mcap["seconds"]),
            "CSV -> MCAP peak RSS (MiB)": to_mcap["peak_rss_MiB"],
            "MCAP size (MiB, zstd)": to_mcap["output_MiB"],
            "MCAP -> CSV (s)": to_csv["seconds"],
            "MCAP -> CSV rows/s": round(rows / to_csv["seconds"]),
            "MCAP -> CSV peak RSS (MiB)": to_csv["peak_rss_MiB"],
        }


if __name__ == "__main__":
    for key, value in run(float(sys.argv[1]) if len(sys.argv) > 1 else 3600.0).items():
        print(f"{key:32s} {value}")
