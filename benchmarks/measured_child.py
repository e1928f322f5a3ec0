"""One `python -m gateway ...` command run in a child process, measured as its own: wall seconds, CPU
seconds (user + system, from wait4) and peak RSS. The peak is the child's own address space's high-water
mark (VmHWM, read by the child at exit): wait4's ru_maxrss would start from this process's size at the
spawn (Linux carries the parent's mark across fork/vfork and exec), so the harness's memory would count."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PEAK_MARK = "measured_child peak_rss_kib="

# runs the gateway's command line as `python -m gateway` does, and says its own peak at exit
_WRAPPER = f"""
import atexit, resource, sys
def _peak():
    try:
        with open("/proc/self/status") as f:
            kib = next(int(line.split()[1]) for line in f if line.startswith("VmHWM:"))
    except (OSError, StopIteration):
        kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # (KiB on Linux; bytes on macOS)
    print("{PEAK_MARK}%d" % kib, file=sys.stderr, flush=True)
atexit.register(_peak)
sys.argv = ["gateway"] + sys.argv[1:]
from gateway.cli.main import main
sys.exit(main())
"""


def run_gateway(args: list[str]) -> dict:
    """`python -m gateway ARGS` in a child: {"seconds", "cpu_s", "peak_rss_MiB", "log"} (its last
    stderr line). RuntimeError with its stderr if it fails."""
    started = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", _WRAPPER, *args], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    err_bytes = proc.stderr.read()  # (read before waiting: a full pipe would stall the child)
    _, status, usage = os.wait4(proc.pid, 0)
    elapsed = time.perf_counter() - started
    proc.returncode = os.waitstatus_to_exitcode(status)
    proc.stderr.close()
    lines = err_bytes.decode(errors="replace").strip().splitlines()
    peaks = [int(line.removeprefix(PEAK_MARK)) for line in lines if line.startswith(PEAK_MARK)]
    lines = [line for line in lines if not line.startswith(PEAK_MARK)]
    if proc.returncode != 0:
        raise RuntimeError(f"python -m gateway {' '.join(args)} failed: {' / '.join(lines[-3:])}")
    return {"seconds": elapsed, "cpu_s": usage.ru_utime + usage.ru_stime,
            "peak_rss_MiB": (peaks[-1] if peaks else usage.ru_maxrss) / 1024, "log": lines[-1] if lines else ""}
