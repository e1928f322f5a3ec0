"""The first picture after opening the dashboard, in headless Chromium (Debian's, software WebGL) on a real
gateway streaming the simulator (`sim@100`), 1280x800, a fresh browser profile per run (nothing cached):
the time from navigation to the 3D view's first picture on screen, and where it goes: the render
worker started (index.html's entry, dashboard-start.js, starts it, shows its first picture and only then
loads main.js), its module graph (three.js, the board) loaded, its WebGL context and the board built
("ready"), the first picture's own draw (the shaders compile in it; in the worker it also waits for the
GPU process to finish the picture), main.js's modules loaded, the first message from the gateway handled. Several runs, each figure's median
and spread (min-max).

The page measures itself (`?benchmark=0.5&warmup=0`: one console line once the first picture is on screen
and a sample came) and nothing is attached to it. The anchor in the same run: the same page drawing its
view in the page (`?render=page`, no worker), and the ratio of the medians. The load average is printed
with each run.

    python -m benchmarks first-picture
    python -m benchmarks.bench_first_picture [--runs N] [--source SPEC] [--no-anchor]
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time

from benchmarks.bench_dashboard import BENCHMARK_LINE, VIEWPORT, WINDOW_EXTRA_HEIGHT_PX
from benchmarks.bench_view_drag import _start_gateway
from tests.conftest import CHROMIUM_ARGS, chromium_executable

# (the page's figures, ms since navigation; None where the mode has none)
PARTS = [("worker_started_ms", "worker started"), ("worker_loaded_ms", "worker's modules loaded"),
         ("worker_ready_ms", "worker ready (WebGL, board)"), ("main_module_ms", "main.js loaded"),
         ("first_message_ms", "first message"), ("first_draw_ms", "first draw took"),
         ("first_picture_ms", "first picture")]


def measure(source: str, http_url: str, render: str = "worker", wait_s: float = 120.0) -> dict:
    """One fresh browser opening the page once: the page's start-up figures (ms) and the load."""
    exe = chromium_executable()
    if exe is None:
        raise RuntimeError("no Chromium found (install Debian's chromium: scripts/install-system-deps.sh)")
    load_before = os.getloadavg()[0]
    width, height = VIEWPORT
    lines: queue.Queue[str] = queue.Queue()
    with tempfile.TemporaryDirectory(prefix="imuscope-bench-", ignore_cleanup_errors=True) as profile:
        url = f"{http_url}/?benchmark=0.5&warmup=0" + ("&render=page" if render == "page" else "")
        cmd = [exe, "--headless", "--no-sandbox", "--no-first-run", "--no-default-browser-check",
               f"--user-data-dir={profile}", "--screen-info={1600x1200}",
               f"--window-size={width},{height + WINDOW_EXTRA_HEIGHT_PX}",
               "--enable-logging=stderr", "--v=0", *CHROMIUM_ARGS, url]
        browser = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                   text=True, errors="replace", start_new_session=True)
        threading.Thread(target=lambda: [lines.put(line) for line in browser.stderr], daemon=True).start()
        try:
            deadline = time.monotonic() + wait_s
            while True:
                try:
                    line = lines.get(timeout=max(0.1, deadline - time.monotonic()))
                except queue.Empty:
                    raise RuntimeError(f"the page printed no benchmark line in {wait_s:g} s ({url})") from None
                if m := BENCHMARK_LINE.search(line):
                    view = json.loads(m.group(1))["view_3d"]
                    break
        finally:
            os.killpg(browser.pid, signal.SIGKILL)
            browser.wait(10)
    row = {key: view.get(key) for key, _ in PARTS}
    row.update(source=source, render=view["mode"], load_before=load_before, load_after=os.getloadavg()[0])
    return row


def row_line(i: int, row: dict) -> str:
    parts = ", ".join(f"{name} {row[key]:.0f}" for key, name in PARTS if row.get(key) is not None)
    return f"  run {i} ({row['render']}): {parts} ms; load {row['load_before']:.2f} -> {row['load_after']:.2f}"


def summary(rows: list[dict]) -> dict:
    """key -> (median, min, max) over the runs that have it."""
    out = {}
    for key, _ in PARTS:
        values = [r[key] for r in rows if r.get(key) is not None]
        if values:
            out[key] = (statistics.median(values), min(values), max(values))
    return out


def summary_line(label: str, s: dict) -> str:
    return f"{label}: " + ", ".join(f"{name} {s[key][0]:.0f} ({s[key][1]:.0f}-{s[key][2]:.0f})"
                                    for key, name in PARTS if key in s) + " ms (median (min-max))"


def run(runs: int = 5, source: str = "sim@100", anchor: bool = True) -> list[dict]:
    gateway, http_url = _start_gateway(source)
    rows: list[dict] = []
    try:
        for i in range(1, runs + 1):  # worker and page alternate: both see the same load over the run
            for render in (("worker", "page") if anchor else ("worker",)):
                rows.append(measure(source, http_url, render))
                print(row_line(i, rows[-1]), flush=True)
    finally:
        gateway.terminate()
        gateway.wait(10)
    worker = summary([r for r in rows if r["render"] == "worker"])
    print(summary_line(f"{source}, 3D in the render worker, {runs} runs", worker), flush=True)
    if anchor:
        page = summary([r for r in rows if r["render"] == "page"])
        print(summary_line(f"{source}, 3D in the page (anchor), {runs} runs", page), flush=True)
        if "first_picture_ms" in worker and "first_picture_ms" in page:
            print(f"    worker / page first picture (medians, same run): "
                  f"{worker['first_picture_ms'][0] / page['first_picture_ms'][0]:.2f}", flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_first_picture", description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="page openings per mode (default 5)")
    parser.add_argument("--source", default="sim@100", help="the gateway's --source (default sim@100)")
    parser.add_argument("--no-anchor", action="store_true", help="skip the in-page (?render=page) runs")
    args = parser.parse_args(argv)
    if not 1 <= args.runs <= 50:
        parser.error("--runs must be 1..50")
    run(args.runs, args.source, anchor=not args.no_anchor)
    return 0


if __name__ == "__main__":
    sys.exit(main())
