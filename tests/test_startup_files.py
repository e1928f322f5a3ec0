"""The files a gateway writes are opened once its port is bound, and every byte-stream source can
keep a raw capture."""

from __future__ import annotations

import asyncio
import socket
import subprocess
import sys
import time

import pytest

from conftest import ROOT, timeout_s


def run_gateway(*args: str, timeout: float = 30) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gateway", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout_s(timeout))


@pytest.mark.slow
def test_a_busy_port_leaves_no_recording_behind_and_the_retry_records(tmp_path, gateway_process):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        failed = run_gateway("--source", "sim", "--port", str(port), "--record", str(tmp_path / "run.csv"))
    assert failed.returncode == 1 and "cannot listen" in failed.stderr and "Traceback" not in failed.stderr
    assert not (tmp_path / "run.csv").exists()  # before the fix: a header-only file that blocked the retry
    g = gateway_process("--source", "sim", "--record", str(tmp_path / "run.csv"))
    g.wait_for_line("recording to")
    deadline = time.monotonic() + timeout_s(10)
    while (tmp_path / "run.csv").stat().st_size < 2000 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert (tmp_path / "run.csv").read_text().count("\n") > 10


def test_a_recording_that_cannot_be_written_is_one_line(tmp_path):
    r = run_gateway("--source", "sim", "--port", "0", "--record", "/dev/full", "--force")
    assert r.returncode in (1, 2) and "Traceback" not in r.stderr + r.stdout
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


@pytest.mark.external
def test_the_firmware_in_the_simulator_can_keep_a_raw_capture(tmp_path, gateway_process):
    capture = tmp_path / "raw.bin"
    g = gateway_process("--source", "firmware-sim:rest", "--record-raw", str(capture))
    deadline = time.monotonic() + timeout_s(30)
    while (not capture.exists() or capture.stat().st_size < 3000) and time.monotonic() < deadline:
        time.sleep(0.05)
    g.stop()
    assert capture.stat().st_size >= 3000, g.lines[-5:]
    assert asyncio.run(samples_played_from(capture, 50)) == 50  # it plays back through the decoder


async def samples_played_from(capture, count: int) -> int:
    from gateway.sample import ImuSample
    from gateway.sources.raw_replay import RawReplaySource
    got = 0
    async with asyncio.timeout(timeout_s(20)):
        async for event in RawReplaySource(str(capture), speed=100.0).events():
            got += isinstance(event, ImuSample)
            if got == count:
                break
    return got
