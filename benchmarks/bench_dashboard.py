"""Dashboard frames per second in headless Chromium (Debian's, software WebGL), on a real gateway
streaming the simulator at 100 and 400 Hz, 1280x800, the 3D view and every chart shown; and where a
frame's time goes: the page's own profile (web/src/frame-profile.js) gives the JavaScript ms per
frame of each part (the 3D view's share of the page: its pose posted to the render worker; each
chart's redraw, the readouts and panels, the message handling); the rest of the frame interval is the
browser (style, layout, paint, compositing) and idle time. The 3D view's own drawing runs in its
render worker (web/src/render-worker.js): its frames per second and ms per drawn frame are printed
apart.

Nothing is attached to the browser while it measures: the page measures itself (`?benchmark=S`) and
prints one console line, read here from Chromium's log. It measures once the charts hold a whole
window (10 s of sensor time, the steady state), so a row takes ~S + 13 s. (A DevTools client such as Playwright gets an
event for every WebSocket message: at 100 Hz its two processes took ~12 % of a core of this 2-core
machine, and the page's fps with them.)

The anchor in the same run: the same page drawing its 3D view in the page (`?render=page`, as before
the render worker), and the ratio; `run()` also measures the stream at rest, where the 3D view hardly
draws: what the machine gives the page at all right now. The load average is printed before and after
each row (the benchmark's own browser and gateway raise it by ~1 on this machine).

    python -m benchmarks dashboard                 (rest 100 Hz, then motion 100 and 400 Hz, each with its anchor; 10 s each)
    python -m benchmarks.bench_dashboard [--seconds S] [--rate HZ ...] [--scenario NAME] [--no-anchor]
    python -m benchmarks.bench_dashboard --spectrum [--scenario vibration] ...   (the spectrum chart on,
        its computing and drawing as "spectrum" in the budget; the anchor: the same page with it off)
    python -m benchmarks.bench_dashboard --device-scale 3 [--rate HZ]   (a screen of device scale 3: the 3D
        view at its pixel ratio; the anchor: the same page at device scale 1)
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading

from benchmarks.bench_fanout import ROOT
from tests.conftest import CHROMIUM_ARGS, chromium_executable

VIEWPORT = (1280, 800)
# New headless Chromium's page is 143 px shorter than its window (measured with Chromium 156: the
# page says innerHeight); the row checks the viewport the page reports, so a change shows as an error.
WINDOW_EXTRA_HEIGHT_PX = 143
BENCHMARK_LINE = re.compile(r"imuscope-benchmark (\{.*\})")


def _start(scenario: str, rate_hz: float) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-m", "gateway", "--source", f"sim:{scenario}@{rate_hz:g}", "--port", "0"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in proc.stdout:
        if "dashboard at" in line:
            threading.Thread(target=proc.stdout.read, daemon=True).start()  # keep its pipe drained
            return proc, line.split("dashboard at ", 1)[1].split()[0].rstrip("/")
    raise RuntimeError("gateway did not start")


def _page_budget(url: str, seconds: float, wait_s: float = 60.0, device_scale: float = 1.0) -> dict:
    """Opens `url` (with ?benchmark=S) in a headless Chromium of its own and returns the page's budget;
    no budget line `wait_s` after the measured window: RuntimeError."""
    exe = chromium_executable()
    if exe is None:
        raise RuntimeError("no Chromium found (install Debian's chromium: scripts/install-system-deps.sh)")
    width, height = VIEWPORT
    with tempfile.TemporaryDirectory(prefix="imuscope-bench-", ignore_cleanup_errors=True) as profile:
        cmd = [exe, "--headless", "--no-sandbox", "--no-first-run", "--no-default-browser-check",
               f"--user-data-dir={profile}", "--screen-info={1600x1200}",
               f"--window-size={width},{height + WINDOW_EXTRA_HEIGHT_PX}",
               *([f"--force-device-scale-factor={device_scale:g}"] if device_scale != 1.0 else []),
               "--enable-logging=stderr", "--v=0", *CHROMIUM_ARGS, url]
        browser = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                   text=True, errors="replace", start_new_session=True)
        kill = lambda: os.killpg(browser.pid, signal.SIGKILL)  # noqa: E731 (the browser and its child processes)
        timer = threading.Timer(seconds + wait_s, kill)  # no line by then: the page never measured
        timer.start()
        try:
            for line in browser.stderr:
                m = BENCHMARK_LINE.search(line)
                if m:
                    return json.loads(m.group(1))
            raise RuntimeError(f"the page printed no benchmark line in {seconds + wait_s:g} s ({url})")
        finally:
            timer.cancel()
            try:
                kill()
            except ProcessLookupError:
                pass
            browser.wait(10)


def measure(rate_hz: float, scenario: str, seconds: float = 10.0, render: str = "worker",
            spectrum: str | None = None, device_scale: float = 1.0, scale: float | None = None) -> dict:
    """One row: the page's fps and frame budget with the stream at `rate_hz`; render 'worker' or 'page';
    spectrum: the sensor whose spectrum chart is shown (None: off, the default page); device_scale: the
    screen's device pixel ratio (Chromium's --force-device-scale-factor); scale: the page's ?scale= (3D
    render scale; None: its own choice)."""
    load_before = os.getloadavg()[0]
    gateway, http_url = _start(scenario, rate_hz)
    try:
        query = f"?benchmark={seconds:g}" + ("&render=page" if render == "page" else "") + \
            (f"&spectrum={spectrum}" if spectrum else "") + (f"&scale={scale:g}" if scale is not None else "")
        budget = _page_budget(http_url + "/" + query, seconds, device_scale=device_scale)
    finally:
        gateway.terminate()
        gateway.wait(10)
    if tuple(budget["viewport"]) != VIEWPORT:
        raise RuntimeError(f"the page was {budget['viewport'][0]}x{budget['viewport'][1]}, not {VIEWPORT[0]}x{VIEWPORT[1]}")
    per_second = budget["fps_per_second"]
    view = budget["view_3d"]
    row = {"rate_hz": rate_hz, "scenario": scenario, "render": view["mode"], "spectrum": spectrum,
           "device_scale": device_scale, "pixel_ratio": view.get("pixel_ratio"), "fps_mean": budget["fps"],
           "fps_worst_second": min(per_second) if per_second else 0.0,
           "frame_ms": budget["frame_interval_ms"], "js_ms": budget["js_ms_per_frame"]}
    for part in sorted(budget["ms_per_frame"]):
        row[f"{part.replace(' ', '_')}_ms"] = budget["ms_per_frame"][part]
    row["browser_and_idle_ms"] = budget["frame_interval_ms"] - budget["js_ms_per_frame"]
    row["frames_3d_drawn_share"] = budget["frames_3d_drawn"] / budget["frames"] if budget["frames"] else 0.0
    row["view_3d_fps"] = view["fps"]
    row["view_3d_draw_ms"] = view["ms_per_drawn_frame"]
    row["received"] = budget["samples_received"]
    row["dropped"] = budget["dropped"]
    row["sensor_from_s"], row["sensor_to_s"] = budget["sensor_time_s"]
    row["load_before"] = load_before  # the previous row's browser and gateway may still be in it
    row["load_after"] = os.getloadavg()[0]  # this row's own browser and gateway are in it
    return row


def budget_lines(row: dict) -> list[str]:
    """A frame-time budget: each part's ms per frame and its share of the frame interval."""
    frame = row["frame_ms"]
    where = "the render worker" if row["render"] == "worker" else "the page"
    spectrum = f", {row['spectrum']} spectrum chart on" if row.get("spectrum") else ""
    if row.get("device_scale", 1.0) != 1.0 or row.get("pixel_ratio") not in (None, 0.5, 1.0):
        spectrum += f", device scale {row['device_scale']:g} (3D pixel ratio {row['pixel_ratio']})"
    lines = [f"{row['scenario']} @ {row['rate_hz']:g} Hz{spectrum}, 3D drawn in {where}: {row['fps_mean']:.1f} fps mean, worst second "
             f"{row['fps_worst_second']:.0f}; frame {frame:.2f} ms (60 fps: 16.67 ms); {row['received']} samples, "
             f"{row['dropped']} dropped; sensor time {row['sensor_from_s']:.1f}-{row['sensor_to_s']:.1f} s; "
             f"load average before {row['load_before']:.2f}, after {row['load_after']:.2f}",
             f"    3D view: asked to draw in {100 * row['frames_3d_drawn_share']:.0f} % of the page's frames (the board turned), "
             f"drew {row['view_3d_fps']:.1f} frames/s in {where}, {row['view_3d_draw_ms']:.2f} ms JavaScript per drawn frame"]
    for key, value in row.items():
        if key.endswith("_ms") and key not in ("frame_ms", "js_ms", "view_3d_draw_ms") and value > 0:  # (a hidden chart: 0)
            lines.append(f"    {key.removesuffix('_ms').replace('_', ' '):32s} {value:7.3f} ms  {100 * value / frame:5.1f} %")
    lines.append(f"    {'JavaScript in all':32s} {row['js_ms']:7.3f} ms  {100 * row['js_ms'] / frame:5.1f} %")
    return lines


def ratio_line(row: dict, anchor: dict) -> str:
    return (f"    worker / page (same run): fps mean {row['fps_mean'] / anchor['fps_mean']:.3f}, worst second "
            f"{row['fps_worst_second'] / max(anchor['fps_worst_second'], 1):.3f} "
            f"({row['fps_mean']:.1f} vs {anchor['fps_mean']:.1f}; {row['fps_worst_second']:.0f} vs {anchor['fps_worst_second']:.0f})")


def _measure_pair(rate: float, scenario: str, seconds: float, anchor: bool) -> list[dict]:
    row = measure(rate, scenario, seconds)
    print("\n".join(budget_lines(row)), flush=True)
    if not anchor:
        return [row]
    page = measure(rate, scenario, seconds, render="page")
    print("\n".join(budget_lines(page)), flush=True)
    print(ratio_line(row, page), flush=True)
    return [row, page]


def _measure_spectrum(rate: float, scenario: str, seconds: float, anchor: bool) -> list[dict]:
    """The spectrum chart on (gyro, three axes), and the same page with it off (the anchor)."""
    row = measure(rate, scenario, seconds, spectrum="gyro")
    print("\n".join(budget_lines(row)), flush=True)
    if not anchor:
        return [row]
    off = measure(rate, scenario, seconds)
    print("\n".join(budget_lines(off)), flush=True)
    print(f"    spectrum on / off (same run): fps mean {row['fps_mean'] / off['fps_mean']:.3f}, worst second "
          f"{row['fps_worst_second'] / max(off['fps_worst_second'], 1):.3f}; the spectrum's JavaScript "
          f"{row.get('spectrum_ms', 0.0):.3f} ms per frame", flush=True)
    return [row, off]


def _measure_device_scale(rate: float, scenario: str, seconds: float, scale: float) -> list[dict]:
    """The page on a screen of device scale `scale` with the 3D view at its pixel ratio, and the same
    screen with the 3D view at 0.5 render pixels per CSS pixel (?scale=: the old cap of 1 times the
    software half-resolution rule; the anchor), then the page at device scale 1 (the whole page's cost
    of the dense screen)."""
    row = measure(rate, scenario, seconds, device_scale=scale)
    print("\n".join(budget_lines(row)), flush=True)
    old = measure(rate, scenario, seconds, device_scale=scale, scale=0.5 / min(scale, 2.0))
    print("\n".join(budget_lines(old)), flush=True)
    plain = measure(rate, scenario, seconds)
    print("\n".join(budget_lines(plain)), flush=True)
    print(f"    device scale {scale:g}, 3D pixel ratio {row['pixel_ratio']} / {old['pixel_ratio']} (same run): fps mean "
          f"{row['fps_mean'] / old['fps_mean']:.3f}, worst second {row['fps_worst_second'] / max(old['fps_worst_second'], 1):.3f}; "
          f"3D {row['view_3d_draw_ms']:.2f} vs {old['view_3d_draw_ms']:.2f} ms per drawn frame", flush=True)
    print(f"    device scale {scale:g} / 1 (same run): fps mean {row['fps_mean'] / plain['fps_mean']:.3f}, worst second "
          f"{row['fps_worst_second'] / max(plain['fps_worst_second'], 1):.3f}; 3D {row['view_3d_draw_ms']:.2f} vs "
          f"{plain['view_3d_draw_ms']:.2f} ms per drawn frame, pixel ratio {row['pixel_ratio']} vs {plain['pixel_ratio']}",
          flush=True)
    return [row, old, plain]


def run(seconds: float = 10.0) -> list[dict]:
    rows = [measure(100.0, "rest", seconds)]
    print("\n".join(budget_lines(rows[0])), flush=True)
    for rate in (100.0, 400.0):
        rows += _measure_pair(rate, "motion", seconds, anchor=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_dashboard", description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="measured window per run (default 10)")
    parser.add_argument("--rate", type=float, action="append", help="sample rate(s) in Hz (default: 100 and 400)")
    parser.add_argument("--scenario", default="motion", choices=("rest", "motion", "bumps", "vibration"))
    parser.add_argument("--no-anchor", action="store_true", help="skip the anchor run beside each")
    parser.add_argument("--spectrum", action="store_true",
                        help="the spectrum chart on (anchor: the same page with it off, not ?render=page)")
    parser.add_argument("--device-scale", type=float, default=None, metavar="K",
                        help="a screen of device scale K, e.g. 3 (anchor: the same page at 1)")
    args = parser.parse_args(argv)
    if args.seconds < 2:
        parser.error("--seconds must be at least 2 (the worst second needs whole seconds)")
    if args.device_scale is not None and not 0.5 <= args.device_scale <= 4:
        parser.error("--device-scale must be 0.5..4")
    for rate in args.rate or [100.0, 400.0]:
        if args.device_scale is not None:
            _measure_device_scale(rate, args.scenario, args.seconds, args.device_scale)
            continue
        pair = _measure_spectrum if args.spectrum else _measure_pair
        pair(rate, args.scenario, args.seconds, anchor=not args.no_anchor)
    return 0


if __name__ == "__main__":
    sys.exit(main())
