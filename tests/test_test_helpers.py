"""The suite's own helpers (tests/conftest.py, tests/gateway_harness.py): scaled waits, the pty, a free port."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time

import pytest

from conftest import ROOT, PtyPort, free_port, timeout_s
from gateway_harness import wait_until


def test_the_timeout_scale_reaches_timeout_s():
    code = "import conftest; print(conftest.timeout_s(2.0))"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT / "tests", capture_output=True, text=True,
                         env={**os.environ, "IMUSCOPE_TIMEOUT_SCALE": "3"}, timeout=timeout_s(30), check=True)
    assert float(out.stdout) == 6.0


async def test_wait_until_returns_when_the_condition_holds_and_fails_after_the_scaled_timeout():
    start = time.monotonic()
    await wait_until(lambda: time.monotonic() - start > 0.05, timeout=5.0)
    with pytest.raises(AssertionError, match="timed out waiting for nothing"):
        await wait_until(lambda: False, timeout=0.1, what="nothing")
    assert time.monotonic() - start >= 0.05 + timeout_s(0.1)


def test_free_port_can_be_bound():
    port = free_port()
    with socket.socket() as s:
        s.bind(("127.0.0.1", port))


def test_a_pty_port_carries_bytes_and_unplugs(tmp_path):
    port = PtyPort(tmp_path / "ttyIMU")
    master, path = port
    assert path == str(tmp_path / "ttyIMU") and os.path.realpath(path).startswith("/dev/pts/")
    fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
    try:
        port.write(b"\x00\x01hello")
        got = b""
        deadline = time.monotonic() + timeout_s(5)
        while len(got) < 7 and time.monotonic() < deadline:
            got += os.read(fd, 16)
        assert got == b"\x00\x01hello"  # raw: no line discipline in the way
    finally:
        os.close(fd)
    port.unplug()
    assert not (tmp_path / "ttyIMU").exists()
    port.plug()
    assert os.path.exists(port.path)
    port.close()


def test_the_pty_port_fixture(pty_port):
    master, path = pty_port
    assert os.isatty(master) and path.startswith("/dev/pts/")


@pytest.mark.slow
def test_waiting_for_a_line_of_a_silent_gateway_ends_at_the_deadline(gateway_process):
    g = gateway_process("--source", "sim:rest")
    start = time.monotonic()
    with pytest.raises(AssertionError, match="no line with 'a line it never prints'"):
        g.wait_for_line("a line it never prints", timeout=0.5)
    assert timeout_s(0.5) <= time.monotonic() - start < timeout_s(0.5) + 5.0
    assert "dashboard at" in g.stop()
