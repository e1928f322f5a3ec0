"""The 3D view under the hand, in headless Chromium (Debian's, software WebGL), on a real gateway streaming
the simulator (`sim@100` by default), 1280x800: a mouse drag that circles over the view for S seconds,
and for each of its moves the time until the picture that shows it is on screen (the page measures it:
web/src/scene.js dragStats(), from the event's timeStamp to the frame after the picture's frame began),
p50 / p90 / max; the pictures per second shown while dragging beside the page's frame rate; and when
the page's first picture came after opening (and when its render worker started).

Nothing but the mouse is attached: the page measures itself (`?benchmark=S&warmup=2`) and prints one
console line, read from Chromium's log; the drag is sent through the DevTools protocol of the page's
target with no domain enabled (so no event per WebSocket message comes back, unlike a Playwright client).

The anchor in the same run: the same page drawing its view in the page (`?render=page`), and the ratio.
The load average is printed before and after each row.

    python -m benchmarks view-drag
    python -m benchmarks.bench_view_drag [--seconds S] [--source SPEC] [--no-anchor]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import queue
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

from websockets.sync.client import connect

from benchmarks.bench_dashboard import BENCHMARK_LINE, VIEWPORT, WINDOW_EXTRA_HEIGHT_PX
from benchmarks.bench_fanout import ROOT
from tests.conftest import CHROMIUM_ARGS, chromium_executable

DEVTOOLS_LINE = re.compile(r"DevTools listening on ws://127\.0\.0\.1:(\d+)/")
MOVES_PER_S = 60  # a mouse's moves while dragging (a typical mouse reports 60-125 Hz; Chromium coalesces per frame)
DRAG_RADIUS_PX = 90


def _start_gateway(source: str) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-m", "gateway", "--source", source, "--port", "0"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in proc.stdout:
        if "dashboard at" in line:
            threading.Thread(target=proc.stdout.read, daemon=True).start()
            return proc, line.split("dashboard at ", 1)[1].split()[0].rstrip("/")
    raise RuntimeError("gateway did not start")


def _percentile(values: list[float], p: float) -> float:
    if not values:
        return float("nan")
    s = sorted(values)
    return s[min(len(s) - 1, max(0, math.ceil(p / 100 * len(s)) - 1))]


class _Mouse:
    """Input.dispatchMouseEvent on the page's DevTools target (nothing else asked, no events back)."""

    def __init__(self, ws):
        self.ws = ws
        self.next_id = 1

    def send(self, kind: str, x: float, y: float, buttons: int) -> None:
        params = {"type": kind, "x": x, "y": y, "button": "left" if kind != "mouseMoved" or buttons else "none",
                  "buttons": buttons, "clickCount": 1 if kind != "mouseMoved" else 0}
        self.ws.send(json.dumps({"id": self.next_id, "method": "Input.dispatchMouseEvent", "params": params}))
        self.next_id += 1
        self.ws.recv(timeout=10)  # its answer (each event is dispatched before the next is sent)


def _drag_until(devtools_port: int, centre: tuple[float, float], stop: threading.Event) -> None:
    """Presses the mouse at `centre` + radius and circles it, MOVES_PER_S moves a second, until `stop`."""
    with urllib.request.urlopen(f"http://127.0.0.1:{devtools_port}/json/list", timeout=10) as r:
        page = next(t for t in json.load(r) if t.get("type") == "page")
    with connect(page["webSocketDebuggerUrl"], max_size=None, open_timeout=10) as ws:
        mouse = _Mouse(ws)
        cx, cy = centre
        mouse.send("mouseMoved", cx + DRAG_RADIUS_PX, cy, 0)
        mouse.send("mousePressed", cx + DRAG_RADIUS_PX, cy, 1)
        t0 = time.monotonic()
        n = 0
        while not stop.is_set():
            n += 1
            a = 2 * math.pi * 0.5 * n / MOVES_PER_S  # half a circle per second
            mouse.send("mouseMoved", cx + DRAG_RADIUS_PX * math.cos(a), cy + DRAG_RADIUS_PX * math.sin(a), 1)
            time.sleep(max(0.0, t0 + n / MOVES_PER_S - time.monotonic()))
        mouse.send("mouseReleased", cx, cy, 0)


def measure(source: str, seconds: float, render: str = "worker", wait_s: float = 120.0) -> dict:
    """One row: the page's budget while a drag circles over its 3D view for `seconds`."""
    exe = chromium_executable()
    if exe is None:
        raise RuntimeError("no Chromium found (install Debian's chromium: scripts/install-system-deps.sh)")
    load_before = os.getloadavg()[0]
    gateway, http_url = _start_gateway(source)
    width, height = VIEWPORT
    lines: queue.Queue[str] = queue.Queue()
    stop = threading.Event()
    try:
        with tempfile.TemporaryDirectory(prefix="imuscope-bench-", ignore_cleanup_errors=True) as profile:
            url = f"{http_url}/?benchmark={seconds:g}&warmup=2" + ("&render=page" if render == "page" else "")
            cmd = [exe, "--headless", "--no-sandbox", "--no-first-run", "--no-default-browser-check",
                   f"--user-data-dir={profile}", "--screen-info={1600x1200}", "--remote-debugging-port=0",
                   f"--window-size={width},{height + WINDOW_EXTRA_HEIGHT_PX}",
                   "--enable-logging=stderr", "--v=0", *CHROMIUM_ARGS, url]
            browser = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                       text=True, errors="replace", start_new_session=True)
            threading.Thread(target=lambda: [lines.put(line) for line in browser.stderr], daemon=True).start()
            try:
                deadline = time.monotonic() + seconds + wait_s
                port, drag = None, None
                while True:
                    try:
                        line = lines.get(timeout=max(0.1, deadline - time.monotonic()))
                    except queue.Empty:
                        raise RuntimeError(f"the page printed no benchmark line in {seconds + wait_s:g} s ({url})") from None
                    if port is None and (m := DEVTOOLS_LINE.search(line)):
                        port = int(m.group(1))
                    elif "imuscope-benchmark-measuring" in line and drag is None:
                        # the view's middle: the left part of the page (the charts take the right 32 %)
                        drag = threading.Thread(target=_drag_until, args=(port, (width * 0.34, height * 0.45), stop))
                        drag.start()
                    elif m := BENCHMARK_LINE.search(line):
                        budget = json.loads(m.group(1))
                        break
            finally:
                stop.set()
                if drag is not None:
                    drag.join(10)
                os.killpg(browser.pid, signal.SIGKILL)
                browser.wait(10)
    finally:
        gateway.terminate()
        gateway.wait(10)
    view = budget["view_3d"]
    lat = view["input_to_picture_ms"]
    return {"source": source, "render": view["mode"], "seconds": budget["seconds"], "fps": budget["fps"],
            "fps_worst_second": min(budget["fps_per_second"]) if budget["fps_per_second"] else 0.0,
            "moves": len(lat), "p50_ms": _percentile(lat, 50), "p90_ms": _percentile(lat, 90), "max_ms": max(lat, default=float("nan")),
            "pictures_per_s": view["pictures"] / view["drag_s"] if view["drag_s"] > 0 else 0.0,
            "draw_ms": view["ms_per_drawn_frame"], "first_picture_ms": view["first_picture_ms"],
            "worker_started_ms": view["worker_started_ms"], "load_before": load_before, "load_after": os.getloadavg()[0]}


def row_line(row: dict) -> str:
    where = "the render worker" if row["render"] == "worker" else "the page"
    started = f", its worker started at {row['worker_started_ms']:.0f} ms" if row["worker_started_ms"] is not None else ""
    return (f"{row['source']}, 3D drawn in {where}: drag-to-picture p50 {row['p50_ms']:.0f} ms, p90 {row['p90_ms']:.0f} ms, "
            f"max {row['max_ms']:.0f} ms ({row['moves']} moves); {row['pictures_per_s']:.1f} pictures/s while dragging, "
            f"page {row['fps']:.1f} fps (worst second {row['fps_worst_second']:.0f}); {row['draw_ms']:.1f} ms per picture; "
            f"first picture {row['first_picture_ms']:.0f} ms after opening{started}; "
            f"load average before {row['load_before']:.2f}, after {row['load_after']:.2f}")


def run(seconds: float = 8.0, source: str = "sim@100", anchor: bool = True) -> list[dict]:
    rows = [measure(source, seconds)]
    print(row_line(rows[0]), flush=True)
    if anchor:
        rows.append(measure(source, seconds, render="page"))
        print(row_line(rows[1]), flush=True)
        w, p = rows
        print(f"    worker / page (same run): p50 {w['p50_ms'] / p['p50_ms']:.2f}, p90 {w['p90_ms'] / p['p90_ms']:.2f}, "
              f"pictures/s {w['pictures_per_s'] / max(p['pictures_per_s'], 1e-9):.2f}", flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_view_drag", description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=8.0, help="drag time per row (default 8)")
    parser.add_argument("--source", default="sim@100", help="the gateway's --source (default sim@100)")
    parser.add_argument("--no-anchor", action="store_true", help="skip the in-page (?render=page) row")
    args = parser.parse_args(argv)
    if args.seconds < 2:
        parser.error("--seconds must be at least 2")
    run(args.seconds, args.source, anchor=not args.no_anchor)
    return 0


if __name__ == "__main__":
    sys.exit(main())
