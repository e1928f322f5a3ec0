"""Dashboard frames per second in headless Chromium (Debian's, software WebGL), on a real gateway
streaming the simulator at 100 and 400 Hz. The baseline in the same run: the page with the
stream idle (rest scenario) shows what the machine gives at all right now."""

from __future__ import annotations

import time

from playwright.sync_api import sync_playwright

from benchmarks.bench_fanout import start_gateway
from tests.conftest import CHROMIUM_ARGS, chromium_executable


def measure(spec_rate_hz: float, scenario: str, seconds: float = 10.0) -> dict[str, float]:
    gateway, ws_url = start_gateway(spec_rate_hz) if scenario == "motion" else _start(scenario, spec_rate_hz)
    http_url = ws_url.replace("ws://", "http://").removesuffix("/ws")
    try:
        with sync_playwright() as p:
            exe = chromium_executable()
            browser = p.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS) if exe else \
                p.chromium.launch(args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(http_url + "/")
            page.wait_for_function("window.imuscope && window.imuscope.samplesReceived() > 50", timeout=20000)
            page.wait_for_timeout(1000)
            fps = []
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                page.wait_for_timeout(1000)
                fps.append(page.evaluate("window.imuscope.fps()"))
            result = {"rate_hz": spec_rate_hz, "scenario": scenario, "fps_min": min(fps),
                      "fps_mean": sum(fps) / len(fps),
                      "dropped": page.evaluate("window.imuscope.droppedSamples()"),
                      "received": page.evaluate("window.imuscope.samplesReceived()")}
            browser.close()
            return result
    finally:
        gateway.terminate()
        gateway.wait(10)


def _start(scenario: str, rate_hz: float):
    import subprocess
    import sys
    from benchmarks.bench_fanout import ROOT
    proc = subprocess.Popen([sys.executable, "-m", "gateway", "--source", f"sim:{scenario}@{rate_hz:g}", "--port", "0"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in proc.stdout:
        if "dashboard at" in line:
            return proc, line.split("dashboard at ", 1)[1].split()[0].rstrip("/").replace("http://", "ws://") + "/ws"
    raise RuntimeError("gateway did not start")


def run() -> list[dict[str, float]]:
    return [measure(100.0, "rest"), measure(100.0, "motion"), measure(400.0, "motion")]


if __name__ == "__main__":
    for row in run():
        print(row)
