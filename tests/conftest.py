"""Shared fixtures and helpers: the one timeout unit (IMUSCOPE_TIMEOUT_SCALE), a gateway running as a real
subprocess, a pty standing in for a serial port, a free TCP port, and the browser setup."""

from __future__ import annotations

import os
import queue
import re
import socket
import subprocess
import sys
import threading
import time
import tty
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


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port that was free a moment ago (for programs that cannot be told to bind port 0)."""
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


class PtyPort:
    """A pseudo-terminal standing in for a serial port: the test writes the board's bytes to `master`,
    the code under test opens `path`. With `link`, `path` is that stable symlink to the slave (like
    /dev/serial/by-id/...), and `unplug()` / `plug()` take the port away and bring a new one back.
    Unpacks as `(master, path)`."""

    def __init__(self, link: Path | None = None) -> None:
        self.link = link
        self.plug()

    def plug(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        if self.link is None:
            self.path = os.ttyname(self.slave)
            return
        tmp = self.link.with_suffix(".new")
        tmp.unlink(missing_ok=True)
        tmp.symlink_to(os.ttyname(self.slave))
        tmp.replace(self.link)
        self.path = str(self.link)

    def unplug(self) -> None:
        self.close()
        if self.link is not None:
            self.link.unlink(missing_ok=True)

    def write(self, data: bytes) -> None:
        os.write(self.master, data)

    def close_master(self) -> None:
        """The board's side goes away (what an unplug looks like to the reader); closed once."""
        if self.master >= 0:
            os.close(self.master)
            self.master = -1

    def close(self) -> None:
        # each descriptor closed once: a second close could shut a file that reused the number
        self.close_master()
        if self.slave >= 0:
            os.close(self.slave)
            self.slave = -1

    def __iter__(self):
        return iter((self.master, self.path))


@pytest.fixture
def pty_port():
    """A PtyPort for the test (closed after it)."""
    port = PtyPort()
    yield port
    port.close()


class GatewayProcess:
    """`python -m gateway ARGS --port 0` in a subprocess; knows its URL once it is listening. Its output
    is read by a thread, so every wait for a line ends at its (scaled) deadline, even if it goes silent."""

    def __init__(self, *args: str, port: int = 0, cwd: Path = ROOT, command: list[str] | None = None,
                 env: dict[str, str] | None = None) -> None:
        """command: what runs the gateway (default `python -m gateway`); env: its environment."""
        self.args = list(args)
        self.proc = subprocess.Popen(
            [*(command or [sys.executable, "-m", "gateway"]), *self.args, "--port", str(port)],
            cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env={**(os.environ if env is None else env), "PYTHONUNBUFFERED": "1"},
        )
        self.lines: list[str] = []
        self._output: queue.Queue[str | None] = queue.Queue()  # None: the output ended
        self._ended = False
        self._reader = threading.Thread(target=self._read_output, name="gateway-output", daemon=True)
        self._reader.start()
        deadline = time.monotonic() + timeout_s(20)
        while (line := self._next_line(deadline)) is not None:
            m = re.search(r"dashboard at (http://[^/\s]+)/", line)
            if m:
                self.http_url = m.group(1)
                self.ws_url = self.http_url.replace("http://", "ws://") + "/ws"
                return
        self.stop()
        raise RuntimeError("gateway did not start:\n" + "\n".join(self.lines))

    def _read_output(self) -> None:
        for line in self.proc.stdout:
            self._output.put(line.rstrip("\n"))
        self._output.put(None)

    def _next_line(self, deadline: float) -> str | None:
        """The next line of output (also kept in `lines`); None once it ended or the deadline passed."""
        if self._ended:
            return None
        try:
            line = self._output.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            return None
        if line is None:
            self._ended = True
            return None
        self.lines.append(line)
        return line

    def wait_for_line(self, text: str, timeout: float = 10.0) -> str:
        """Reads the gateway's output until a line containing `text` (already read lines count)."""
        for line in self.lines:
            if text in line:
                return line
        deadline = time.monotonic() + timeout_s(timeout)
        while (line := self._next_line(deadline)) is not None:
            if text in line:
                return line
        raise AssertionError(f"no line with {text!r} in:\n" + "\n".join(self.lines))

    def __enter__(self) -> GatewayProcess:
        return self

    def __exit__(self, *exc_info) -> None:
        self.stop()  # a test that fails before its own stop still ends the process

    def stop(self) -> str:
        stop_process(self.proc)
        self._reader.join(timeout_s(10))
        while not self._ended and self._next_line(time.monotonic()) is not None:
            pass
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


@pytest.fixture(autouse=True)
def _scaled_browser_waits(request):
    """Playwright's own waits (expect: 5 s, page actions: 30 s) are stretched by IMUSCOPE_TIMEOUT_SCALE too."""
    if "page" in request.fixturenames:
        from playwright.sync_api import expect
        expect.set_options(timeout=timeout_s(5) * 1000)
        request.getfixturevalue("page").set_default_timeout(timeout_s(30) * 1000)
    yield


# Markers (pyproject.toml; `make test-fast` leaves out browser, external and slow): a test or module
# says so itself (`@pytest.mark.slow`, `pytestmark`), and a test taking one of these fixtures, which
# start an outside program, is `external` by that alone.
EXTERNAL_FIXTURES = frozenset({"mosquitto", "nats", "broker"})  # tests/test_mqtt.py: Debian's brokers


@pytest.hookimpl(tryfirst=True)  # before `-m` selects by the markers
def pytest_collection_modifyitems(config, items):
    """Marks the tests using EXTERNAL_FIXTURES `external`. Browser tests run last: Playwright's sync
    API keeps an event loop running in the main thread for the rest of the session, and
    pytest-asyncio cannot start its own loop after that."""
    for item in items:
        if EXTERNAL_FIXTURES.intersection(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.external)
    items.sort(key=lambda item: item.get_closest_marker("browser") is not None)
