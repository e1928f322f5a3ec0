"""Fan-out: N viewers (in separate client processes) on a gateway streaming the simulator at R Hz.
Prints the delivered share, p50/p99 latency from `rx`, and the gateway's CPU and memory."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CLIENT_PROCESSES = 2


def _proc_cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _proc_rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def start_gateway(rate_hz: float) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-m", "gateway", "--source", f"sim:motion@{rate_hz:g}", "--port", "0",
                             "--max-viewers", "5000"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in proc.stdout:
        if "dashboard at" in line:
            url = line.split("dashboard at ", 1)[1].split()[0].rstrip("/")
            return proc, url.replace("http://", "ws://") + "/ws"
    raise RuntimeError("gateway did not start")


def run_case(viewers: int, rate_hz: float, duration_s: float = 10.0) -> dict[str, float]:
    gateway, url = start_gateway(rate_hz)
    try:
        time.sleep(0.5)
        rss_before = _proc_rss_kib(gateway.pid)
        per = [viewers // CLIENT_PROCESSES + (1 if i < viewers % CLIENT_PROCESSES else 0) for i in range(CLIENT_PROCESSES)]
        clients = [subprocess.Popen([sys.executable, "-m", "benchmarks.fanout_client", url, str(k), str(duration_s)],
                                    cwd=ROOT, stdout=subprocess.PIPE, text=True) for k in per if k]
        time.sleep(2.0)  # connections established
        cpu0, t0 = _proc_cpu_s(gateway.pid), time.monotonic()
        time.sleep(max(0.0, duration_s - 3.0))
        cpu_share = (_proc_cpu_s(gateway.pid) - cpu0) / (time.monotonic() - t0)
        rss_during = _proc_rss_kib(gateway.pid)
        results = [json.loads(c.communicate(timeout=duration_s + 60)[0]) for c in clients]
    finally:
        gateway.terminate()
        gateway.wait(10)
    latencies = np.concatenate([r["latency_ms"] for r in results]) if results else np.array([])
    expected = sum(r["expected"] for r in results)
    return {
        "viewers": viewers, "rate_hz": rate_hz,
        "delivered_share": sum(r["received"] for r in results) / expected if expected else 0.0,
        "p50_ms": float(np.percentile(latencies, 50)) if len(latencies) else float("nan"),
        "p99_ms": float(np.percentile(latencies, 99)) if len(latencies) else float("nan"),
        "gateway_cpu_pct": 100 * cpu_share,
        "kib_per_viewer": (rss_during - rss_before) / viewers if viewers else 0.0,
        "failed_viewers": sum(r["failed"] for r in results),
    }


def run(cases=((1, 100.0), (50, 100.0), (200, 100.0), (10, 400.0))) -> list[dict[str, float]]:
    return [run_case(n, r) for n, r in cases]


if __name__ == "__main__":
    for row in run():
        print(row)
