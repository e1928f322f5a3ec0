"""Fan-out: N viewers (in separate client processes) on a gateway streaming the simulator at R Hz,
beside the anchor (benchmarks/fanout_anchor.py: a bare pre-encoded broadcast of the same stream to
the same clients), run alternately in the same run.

    python -m benchmarks.bench_fanout [--repeats 3] [--viewers 500] [--rate 100] [--seconds 10]

For each case it prints, as the median and the range over the repeats: the worst viewer's
delivered share (samples received with `rx` in the common window over those the gateway
published in it), the mean share, p50/p99 latency (receive time minus `rx`), the server's CPU,
the load clients' CPU, and the machine's other load (busy cores from /proc/stat less the server
and the clients: a neighbour's work that makes figures incomparable), and p99 gateway / anchor.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.machine import machine_busy_s, open_window, proc_cpu_s, proc_rss_kib

ROOT = Path(__file__).resolve().parent.parent
CLIENT_PROCESSES = 2
SETTLE_S = 1.0  # after every viewer is connected (the history bursts are over), the window starts
MESSAGE_BYTES = 366  # the gateway's full sample message at 100 Hz (measured: see `sample_bytes`)


def _wait_for(proc: subprocess.Popen, marker: str) -> str:
    for line in proc.stdout:
        if marker in line:
            return line
    raise RuntimeError(f"the server did not start (no {marker!r})")


def start_gateway(rate_hz: float, tree: Path = ROOT) -> tuple[subprocess.Popen, str]:
    """The gateway of `tree` (this checkout, or another one: `--baseline-tree`)."""
    proc = subprocess.Popen([sys.executable, "-m", "gateway", "--source", f"sim:motion@{rate_hz:g}", "--port", "0",
                             "--max-viewers", "5000"],
                            cwd=tree, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONPATH": str(tree)})
    url = _wait_for(proc, "dashboard at").split("dashboard at ", 1)[1].split()[0].rstrip("/")
    return proc, url.replace("http://", "ws://") + "/ws"


def start_anchor(rate_hz: float, size: int, viewers: int) -> tuple[subprocess.Popen, str]:
    from gateway.serve.hub import BATCH_INTERVAL_S, MANY_VIEWERS  # the same message schedule as the gateway's
    batch_s = BATCH_INTERVAL_S * (2 if viewers > MANY_VIEWERS else 1)
    proc = subprocess.Popen([sys.executable, "-m", "benchmarks.fanout_anchor", str(rate_hz), str(size), str(batch_s)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    port = int(_wait_for(proc, "listening").split()[1])
    return proc, f"ws://127.0.0.1:{port}/ws"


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


def delivered_shares(viewers: list[dict], rate_hz: float, start: float, end: float) -> np.ndarray:
    """Each viewer's received count over the samples published with `rx` in [start, end]: the
    newest and oldest seq any viewer saw in the window, extended to the window's edges at the
    stream's rate (a sample nobody received still counts as published)."""
    seen = [v for v in viewers if v["newest_seq"] >= 0]
    if not seen:
        return np.zeros(len(viewers))
    newest = max(seen, key=lambda v: v["newest_seq"])
    oldest = min(seen, key=lambda v: v["oldest_seq"])
    # (less one sample of slack: rx stamps are not exactly 1/rate apart, batches share a moment)
    last = newest["newest_seq"] + max(0, int((end - newest["newest_rx"]) * rate_hz) - 1)
    first = oldest["oldest_seq"] - max(0, int((oldest["oldest_rx"] - start) * rate_hz) - 1)
    published = max(1, last - first + 1)
    return np.array([min(1.0, v["received"] / published) for v in viewers])


def run_once(target: str, viewers: int, rate_hz: float, seconds: float, query: str = "",
             stalled: int = 0, tree: Path | None = None) -> dict[str, float]:
    if target == "anchor":
        server, url = start_anchor(rate_hz, MESSAGE_BYTES, viewers)
    else:
        server, url = start_gateway(rate_hz, tree or ROOT)
    url += query
    try:
        time.sleep(0.5)
        rss_before = proc_rss_kib(server.pid)
        stalled_sockets = [_stalled_viewer(url) for _ in range(stalled)]
        per = [viewers // CLIENT_PROCESSES + (1 if i < viewers % CLIENT_PROCESSES else 0)
               for i in range(CLIENT_PROCESSES)]
        clients = [subprocess.Popen([sys.executable, "-m", "benchmarks.fanout_client", url, str(k)], cwd=ROOT,
                                    stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True) for k in per if k]
        start, end = open_window(clients, SETTLE_S, seconds)  # every viewer connected (each handshake <= 30 s)
        server_cpu0 = proc_cpu_s(server.pid)
        client_cpu0 = sum(proc_cpu_s(c.pid) for c in clients)
        busy0, t0 = machine_busy_s(), time.monotonic()
        time.sleep(max(0.0, end - time.time()))
        wall = time.monotonic() - t0
        server_cpu = (proc_cpu_s(server.pid) - server_cpu0) / wall
        client_cpu = (sum(proc_cpu_s(c.pid) for c in clients) - client_cpu0) / wall
        other = (machine_busy_s() - busy0) / wall - server_cpu - client_cpu
        rss_during = proc_rss_kib(server.pid)
        results = [json.loads(c.communicate(timeout=seconds + 60)[0]) for c in clients]  # after END + grace
        for s in stalled_sockets:
            s.close()
    finally:
        server.terminate()
        server.wait(10)
    per_viewer = [v for r in results for v in r["viewers"]]
    shares = delivered_shares(per_viewer, rate_hz, start, end)
    latencies = np.concatenate([r["latency_ms"] for r in results]) if results else np.array([])
    return {
        "worst_share": float(shares.min()) if len(shares) else 0.0,
        "mean_share": float(shares.mean()) if len(shares) else 0.0,
        "p50_ms": float(np.percentile(latencies, 50)) if len(latencies) else float("nan"),
        "p99_ms": float(np.percentile(latencies, 99)) if len(latencies) else float("nan"),
        "server_cpu_pct": 100 * server_cpu,
        "clients_cpu_pct": 100 * client_cpu,
        "other_load_cores": other,
        "kib_per_viewer": (rss_during - rss_before) / viewers if viewers else 0.0,
        "failed_viewers": sum(r["failed"] for r in results) + viewers - len(per_viewer),
    }


def _summary(runs: list[dict[str, float]]) -> dict[str, str]:
    out = {}
    for key in runs[0]:
        values = [r[key] for r in runs]
        med = statistics.median(values)
        fmt = "{:.3f}" if "share" in key else "{:.2f}" if key == "other_load_cores" else "{:.1f}"
        out[key] = (fmt.format(med) + (f" ({fmt.format(min(values))}-{fmt.format(max(values))})"
                                       if len(values) > 1 else ""))
    return out


def run_case(viewers: int, rate_hz: float, seconds: float, repeats: int, query: str = "",
             stalled: int = 0, anchor: bool = True, baseline: Path | None = None) -> dict[str, str]:
    gateway_runs, anchor_runs, baseline_runs = [], [], []
    for _ in range(repeats):  # alternate, so a neighbour's load falls on all alike
        gateway_runs.append(run_once("gateway", viewers, rate_hz, seconds, query, stalled))
        if anchor:
            anchor_runs.append(run_once("anchor", viewers, rate_hz, seconds, stalled=stalled))
        if baseline is not None:
            baseline_runs.append(run_once("baseline", viewers, rate_hz, seconds, query, stalled, tree=baseline))
    row = {"case": f"{viewers} viewers @ {rate_hz:g} Hz{' ' + query if query else ''}"
                   f"{f' + {stalled} stalled' if stalled else ''}", "target": "gateway", **_summary(gateway_runs)}
    rows = [row]
    if anchor:
        rows.append({"case": row["case"], "target": "anchor", **_summary(anchor_runs)})
        ratios = [g["p99_ms"] / a["p99_ms"] for g, a in zip(gateway_runs, anchor_runs) if a["p99_ms"] > 0]
        rows[0]["p99_vs_anchor"] = f"{statistics.median(ratios):.2f}x" if ratios else "n/a"
    if baseline is not None:
        rows.append({"case": row["case"], "target": f"baseline ({baseline})", **_summary(baseline_runs)})
    return rows


def sample_bytes() -> dict[str, int]:
    """The size of one sample message on the wire, full and compact (`?fields=q`)."""
    from gateway.serve import wire
    from gateway.filters import make_filter
    from gateway.pipeline import Pipeline
    from gateway.serve.wire import compact_sample as compact
    from gateway.sources.simulator import Simulator
    pipeline = Pipeline(make_filter("vqf"))
    sizes = []
    for sample in list(Simulator("motion", 100.0, seed=1).samples(2.0))[-50:]:
        message = pipeline.process(sample, time.time())
        sizes.append((len(wire.dumps(message)), len(wire.dumps(compact(message)))))
    return {"full_bytes": int(np.median([s[0] for s in sizes])), "compact_bytes": int(np.median([s[1] for s in sizes]))}


def run(repeats: int = 3, seconds: float = 10.0) -> list[dict[str, str]]:
    rows = []
    rows += run_case(1, 100.0, seconds, repeats)
    rows += run_case(100, 100.0, seconds, repeats)
    rows += run_case(500, 100.0, seconds, repeats)
    rows += run_case(500, 100.0, seconds, repeats, query="?fields=q", anchor=False)
    rows += run_case(500, 100.0, seconds, 1, stalled=1, anchor=False)
    rows += run_case(10, 400.0, seconds, 1, anchor=False)
    return rows


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m benchmarks.bench_fanout")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--viewers", type=int, default=None, help="one case only: this many viewers")
    p.add_argument("--rate", type=float, default=100.0)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--query", default="", help="e.g. ?fields=q")
    p.add_argument("--baseline-tree", type=Path, default=None,
                   help="with --viewers: also run the gateway of another checkout (e.g. a git worktree of an "
                        "older commit), alternated with this one")
    args = p.parse_args(argv)
    print(sample_bytes())
    rows = (run_case(args.viewers, args.rate, args.seconds, args.repeats, args.query, baseline=args.baseline_tree)
            if args.viewers else run(args.repeats, args.seconds))
    for row in rows:
        print("  ".join(f"{k}={v}" for k, v in row.items()), flush=True)


if __name__ == "__main__":
    main()
