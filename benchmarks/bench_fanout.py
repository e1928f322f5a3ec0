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


def _stalled_viewer(url: str):
    """A client that completes the handshake and never reads (its receive buffer kept tiny)."""
    import base64
    import socket
    host, port = url.removeprefix("ws://").split("/", 1)[0].split(":")
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.connect((host, int(port)))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET /ws HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
    return s


def _health(url: str) -> dict:
    import urllib.request
    with urllib.request.urlopen(url.replace("ws://", "http://").replace("/ws", "/healthz"), timeout=5) as r:
        return json.loads(r.read())


def run_case(viewers: int, rate_hz: float, duration_s: float = 10.0, stalled: int = 0) -> dict[str, float]:
    gateway, url = start_gateway(rate_hz)
    try:
        time.sleep(0.5)
        rss_before = _proc_rss_kib(gateway.pid)
        stalled_sockets = [_stalled_viewer(url) for _ in range(stalled)]
        per = [viewers // CLIENT_PROCESSES + (1 if i < viewers % CLIENT_PROCESSES else 0) for i in range(CLIENT_PROCESSES)]
        clients = [subprocess.Popen([sys.executable, "-m", "benchmarks.fanout_client", url, str(k), str(duration_s)],
                                    cwd=ROOT, stdout=subprocess.PIPE, text=True) for k in per if k]
        time.sleep(2.0)  # connections established
        cpu0, t0 = _proc_cpu_s(gateway.pid), time.monotonic()
        time.sleep(max(0.0, duration_s - 3.0))
        cpu_share = (_proc_cpu_s(gateway.pid) - cpu0) / (time.monotonic() - t0)
        rss_during = _proc_rss_kib(gateway.pid)
        results = [json.loads(c.communicate(timeout=duration_s + 60)[0]) for c in clients]
        cut = _health(url)["hub"]["viewers_cut"]
        for s in stalled_sockets:
            s.close()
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
        "stalled_viewers": stalled, "stalled_cut": cut,
    }


def run(cases=((1, 100.0), (100, 100.0), (500, 100.0), (10, 400.0))) -> list[dict[str, float]]:
    rows = [run_case(n, r) for n, r in cases]
    rows.append(run_case(500, 100.0, stalled=1))  # plus one viewer that never reads
    return rows


if __name__ == "__main__":
    for row in run():
        print(row)
