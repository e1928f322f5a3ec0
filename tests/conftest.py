"""Shared fixtures: a gateway running as a real subprocess, and the browser setup."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# One unit for every wait in the suite; raise it on a slow machine (IMUSCOPE_TIMEOUT_SCALE=3).
TIMEOUT_SCALE = float(os.environ.get("IMUSCOPE_TIMEOUT_SCALE", "1"))


def timeout_s(seconds: float) -> float:
    return seconds * TIMEOUT_SCALE


def stop_process(proc: subprocess.Popen | None) -> None:
    """SIGTERM, then SIGKILL if it has not ended within 10 s (scaled)."""
    if proc is None or proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(timeout_s(10))
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


class GatewayProcess:
    """`python -m gateway ARGS --port 0` in a subprocess; knows its URL once it is listening."""

    def __init__(self, *args: str, port: int = 0, cwd: Path = ROOT) -> None:
        self.args = list(args)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "gateway", *self.args, "--port", str(port)],
            cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        self.lines: list[str] = []
        deadline = time.monotonic() + timeout_s(20)
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            self.lines.append(line.rstrip("\n"))
            m = re.search(r"dashboard at (http://[^/\s]+)/", line)
            if m:
                self.http_url = m.group(1)
                self.ws_url = self.http_url.replace("http://", "ws://") + "/ws"
                return
        self.stop()
        raise RuntimeError("gateway did not start:\n" + "\n".join(self.lines))

    def wait_for_line(self, text: str, timeout: float = 10.0) -> str:
        """Reads the gateway's output until a line containing `text` (already read lines count)."""
        for line in self.lines:
            if text in line:
                return line
        deadline = time.monotonic() + timeout_s(timeout)
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            self.lines.append(line.rstrip("\n"))
            if text in line:
                return line.rstrip("\n")
        raise AssertionError(f"no line with {text!r} in:\n" + "\n".join(self.lines))

    def stop(self) -> str:
        stop_process(self.proc)
        rest = self.proc.stdout.read() if self.proc.stdout else ""
        self.lines += rest.splitlines()
        return "\n".join(self.lines)


@pytest.fixture
def gateway_process():
    started: list[GatewayProcess] = []

    def start(*args: str, port: int = 0) -> GatewayProcess:
        g = GatewayProcess(*args, port=port)
        started.append(g)
        return g

    yield start
    for g in started:
        g.stop()


# --- browser: Debian's chromium (or IMUSCOPE_CHROMIUM), flags from shared/notes/browser-tests.md ---
CHROMIUM_CANDIDATES = [os.environ.get("IMUSCOPE_CHROMIUM", ""), "/usr/lib/chromium/chromium"]
CHROMIUM_ARGS = [
    "--host-resolver-rules=MAP * ~NOTFOUND , EXCLUDE localhost , EXCLUDE 127.0.0.1",
    "--disable-quic",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-gpu-compositing",
]


def chromium_executable() -> str | None:
    return next((c for c in CHROMIUM_CANDIDATES if c and os.access(c, os.X_OK)), None)


@pytest.fixture(scope="session")
def browser_type_launch_args(browser_type_launch_args):
    exe = chromium_executable()
    args = {**browser_type_launch_args, "args": CHROMIUM_ARGS}
    if exe is not None:
        args["executable_path"] = exe
    # else: Playwright's own browser, if installed; launching fails loudly if not (no skip)
    return args


def pytest_collection_modifyitems(config, items):
    """Browser tests run last: Playwright's sync API keeps an event loop running in the main thread
    for the rest of the session, and pytest-asyncio cannot start its own loop after that."""
    items.sort(key=lambda item: item.get_closest_marker("browser") is not None)
