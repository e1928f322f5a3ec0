"""`calibrate --timeout` also fires when the source sends nothing at all (a board that never speaks)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import threading
import time

import pytest

from conftest import ROOT, timeout_s


@pytest.mark.slow
def test_a_silent_port_times_out_with_one_line_and_saves_nothing(pty_port, tmp_path):
    start = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "gateway", "calibrate", "--source", f"serial:{pty_port.path}", "--steps", "gyro",
         "--device", "silent", "--timeout", "1"],
        cwd=ROOT, capture_output=True, text=True, timeout=timeout_s(30),
        env={**os.environ, "IMUSCOPE_CONFIG_DIR": str(tmp_path / "config")})
    took = time.monotonic() - start
    assert proc.returncode == 1, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "error" in line]
    assert errors == ["python -m gateway calibrate: error: timed out after 1 s in the gyro step; nothing saved"]
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert took >= 1.0
    assert not (tmp_path / "config").exists() or not any((tmp_path / "config").rglob("*.json"))


@pytest.mark.slow
def test_a_board_on_a_serial_port_is_calibrated_through_its_format_announcement(pty_port, tmp_path):
    # The serial source announces the format it found (a SourceFormat event) before the samples:
    # calibrate takes samples only (before: it read `has_raw` of the announcement and crashed).
    stop = threading.Event()

    def board() -> None:  # MotionCal Raw: lines of a board at rest, gyro offset 16 counts = 1 deg/s about x
        while not stop.is_set():
            try:
                pty_port.write(b"Raw:0,0,8192,16,0,0,200,0,-400\r\n" * 10)
            except OSError:
                return
            time.sleep(0.1)

    writer = threading.Thread(target=board, daemon=True)
    writer.start()
    try:
        out = tmp_path / "board.json"
        proc = subprocess.run(
            [sys.executable, "-m", "gateway", "calibrate", "--source", f"serial:{pty_port.path}", "--steps", "gyro",
             "--out", str(out), "--timeout", str(timeout_s(60))],
            cwd=ROOT, capture_output=True, text=True, timeout=timeout_s(90),
            env={**os.environ, "IMUSCOPE_CONFIG_DIR": str(tmp_path / "config")})
    finally:
        stop.set()
        writer.join()
    assert proc.returncode == 0, proc.stderr[-500:]
    assert "Traceback" not in proc.stderr
    offset = json.loads(out.read_text())["gyro_offset_radps"]
    assert offset == pytest.approx([math.radians(1.0), 0.0, 0.0], abs=1e-3)
