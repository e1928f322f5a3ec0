"""Every path the command line takes gives a one-line error, never a traceback (issue 24, finding 8):
a file name the system refuses (300 characters: ENAMETOOLONG) wherever a path goes in, a device
that never ends given as a calibration, a mounting matrix of inf, a calibration whose numbers make
numpy warn."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import ROOT, timeout_s
from gateway.calibration import store
from gateway.calibration.errors import CalibrationError
from gateway.calibration.mounting import alignment_name
from gateway.outputs.csv_recording import CsvRecorder
from gateway.small_files import MAX_SMALL_FILE_BYTES, read_small_text
from gateway.sources.simulator import Simulator

LONG = "a" * 300


def run(*args: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gateway", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout_s(30), env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


def one_line(r: subprocess.CompletedProcess) -> str:
    assert r.returncode in (1, 2), (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr and "Warning" not in r.stderr, r.stderr[-2000:]
    lines = [line for line in r.stderr.splitlines() if "error" in line]
    assert len(lines) == 1, r.stderr[-2000:]
    return lines[0]


@pytest.fixture(scope="module")
def csv_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "run.csv"
    with CsvRecorder(path) as rec:
        for s in Simulator("rest", 50.0, seed=1).samples(0.5):
            rec.write(s, None)
    return path


@pytest.mark.slow
@pytest.mark.parametrize("args", [
    ["export", f"{LONG}.csv", "-o", "out.mcap"],
    ["export", "{csv}", "-o", f"{LONG}.mcap"],
    ["--source", "sim", "--port", "0", "--record", f"{LONG}.csv"],
    ["--source", "sim", "--port", "0", "--recordings-dir", f"{LONG}/x"],
    ["--source", "sim", "--port", "0", "--calibration", f"{LONG}.json"],
    ["--source", f"replay:{LONG}.csv", "--port", "0"],
    ["--source", "sim", "--port", "0", "--calibration", "/dev/zero"],
], ids=["export-in", "export-out", "record", "recordings-dir", "calibration", "replay", "calibration-dev-zero"])
def test_a_path_the_system_refuses_is_one_line(tmp_path, csv_file, args):
    line = one_line(run(*[a.format(csv=csv_file) for a in args], cwd=tmp_path))
    assert "File name too long" in line or "larger than 4 MiB" in line, line
    assert len(line) < 400  # the name is cut in the middle


def test_a_small_file_is_read_with_a_limit(tmp_path):
    big = tmp_path / "big.json"
    big.write_bytes(b" " * (MAX_SMALL_FILE_BYTES + 1))
    with pytest.raises(OSError, match="larger than 4 MiB"):
        read_small_text(big)
    with pytest.raises(CalibrationError, match="larger than 4 MiB"):
        store.load("/dev/zero")


@pytest.mark.parametrize("value", [float("inf"), float("-inf"), float("nan"), 1e300, 0.5])
def test_a_mounting_matrix_of_absurd_numbers_is_a_calibration_error(value):
    with pytest.raises(CalibrationError, match="entries 0, 1 or -1"):
        alignment_name([[value, 0, 0], [0, 1, 0], [0, 0, 1]])


def test_a_huge_soft_iron_matrix_is_one_line_without_numpy_warnings(tmp_path, recwarn):
    path = tmp_path / "cal.json"
    path.write_text(json.dumps({
        "version": 1, "device": "test", "created_unix_s": 1.7e9, "gyro_offset_radps": None, "accel": None,
        "mag": {"hard_iron_uT": [0, 0, 0], "soft_iron": [[1e300, 0, 0], [0, 1e300, 0], [0, 0, 1e300]],
                "field_uT": 50.0},
        "mounting": {"alignment": "+x+y+z", "heading_offset_deg": 0.0}}))
    with pytest.raises(CalibrationError):
        store.load(path)
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)], [str(w.message) for w in recwarn]
