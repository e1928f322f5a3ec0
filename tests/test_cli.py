"""The command line: help, one-line errors with status 2, a clean start and stop."""

import json
import subprocess
import sys
import urllib.request

import pytest

from conftest import ROOT, timeout_s


def gateway(*args, timeout=30):
    return subprocess.run([sys.executable, "-m", "gateway", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout_s(timeout))


@pytest.mark.slow
def test_help_documents_every_option_and_source():
    out = gateway("--help").stdout
    for word in ("--source", "--host", "--port", "--filter", "--record", "sim[:SCENARIO][@RATE_HZ]",
                 "serial:PATH_OR_URL[@BAUD]", "replay:FILE[@SPEED]", "auto", "filter IN.csv -o OUT.csv"):
        assert word in out
    assert "--filter" in gateway("filter", "--help").stdout


@pytest.mark.slow
@pytest.mark.parametrize("args", [
    ["--port", "99999"], ["--port", "http"], ["--filter", "kalman"], ["--source", "sim:spin"],
    ["--source", "sim@0"], ["--source", "serial:/dev/does-not-exist"], ["--source", "replay:missing.csv"],
    ["--source", "tcp:1.2.3.4"], ["--bogus"], ["filter"], ["filter", "missing.csv", "-o", "/tmp/x.csv"],
])
def test_bad_arguments_give_one_line_and_status_2(args):
    result = gateway(*args)
    assert result.returncode == 2, result
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "error" in lines[0]
    assert "Traceback" not in result.stderr


@pytest.mark.slow
@pytest.mark.parametrize("baud", ["99999999999999", "2147483648", "0", "-1", "1.5", "fast", "", "9_600", "9" * 5000])
def test_a_baud_out_of_range_or_not_a_whole_number_gives_one_line_naming_the_range(baud):
    result = gateway("--source", f"serial:/dev/ttyS0@{baud}", "--port", "0")
    assert result.returncode == 2, result
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "BAUD must be a number from 1 to 2147483647" in lines[0]
    assert len(lines[0]) < 300 and "Traceback" not in result.stderr


@pytest.mark.parametrize("what, make", [
    ("a device that is not a terminal", lambda tmp: "/dev/null"),
    ("a regular file", lambda tmp: (tmp / "f.txt").write_text("x") and str(tmp / "f.txt")),
    ("a directory", lambda tmp: str(tmp)),
])
def test_a_path_that_is_no_serial_port_gives_one_line_saying_what_it_is(tmp_path, what, make):
    result = gateway("--source", f"serial:{make(tmp_path)}@9600", "--port", "0")
    assert result.returncode == 2, result
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and what in lines[0] and "Traceback" not in result.stderr


def test_record_refuses_to_overwrite(tmp_path):
    existing = tmp_path / "old.csv"
    existing.write_text("keep me\n")
    result = gateway("--source", "sim", "--record", str(existing), "--port", "0")
    assert result.returncode == 2 and "already exists" in result.stderr
    assert existing.read_text() == "keep me\n"


def test_starts_says_what_it_chose_serves_and_stops_cleanly(gateway_process, tmp_path):
    rec = tmp_path / "rec.csv"
    g = gateway_process("--source", "auto", "--record", str(rec))
    assert any("source auto:" in line for line in g.lines)  # no board here: the simulator
    with urllib.request.urlopen(g.http_url + "/healthz", timeout=timeout_s(5)) as r:
        health = json.loads(r.read())
    assert health["source"]["kind"] in ("sim", "serial") and health["recording"] == str(rec)
    output = g.stop()
    assert g.proc.returncode == 0, output
    assert "stopped after" in output and "Traceback" not in output
    assert rec.read_text().startswith("t,ax,ay,az,gx,gy,gz,mx,my,mz,qw,qx,qy,qz\n")


def test_port_in_use_is_a_clear_error(gateway_process):
    g = gateway_process("--source", "sim")
    port = g.http_url.rsplit(":", 1)[1]
    result = gateway("--source", "sim", "--port", port)
    assert result.returncode == 1
    assert "cannot listen" in result.stderr and "Traceback" not in result.stderr


RECORDING = "t,ax,ay,az,gx,gy,gz,mx,my,mz\n0,0,0,9.81,0,0,0,,,\n0.01,0,0,9.81,0,0,0,,,\n"


@pytest.mark.parametrize("row, output, status, words", [
    ("0.02,zz,0,9.81,0,0,0,,,", "out.csv", 2, "bad.csv:4: column ax: not a number"),  # bad input: usage
    ("0.02,0,0,9.81,0,0,0,,,", "no-such-dir/out.csv", 2, "no such directory"),
    ("0.02,0,0,9.81,0,0,0,,,", "/proc/imuscope-out.csv", 1, "/proc/imuscope-out.csv.partial: No such file"),
])
def test_filter_failures_are_one_line_through_the_one_error_path(tmp_path, row, output, status, words):
    recording = tmp_path / "bad.csv"
    recording.write_text(RECORDING + row + "\n")
    out = output if output.startswith("/") else str(tmp_path / output)
    result = gateway("filter", str(recording), "-o", out)
    assert result.returncode == status, result
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m gateway filter: error: ") and words in lines[0]
    assert not list(tmp_path.glob("*.partial")) and "Traceback" not in result.stderr


def test_a_recording_that_cannot_be_created_once_the_port_is_bound_is_status_1():
    result = gateway("--source", "sim", "--record", "/proc/imuscope-test.csv", "--port", "0")
    assert result.returncode == 1, result
    errors = [line for line in result.stderr.splitlines() if "error" in line]
    assert errors == ["imuscope: error: cannot record: /proc/imuscope-test.csv: cannot create: No such file or directory"]
    assert "Traceback" not in result.stderr


def test_a_foxglove_port_in_use_is_one_line_and_status_1():
    import socket
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        result = gateway("--source", "sim", "--port", "0", "--foxglove", f"127.0.0.1:{port}")
    assert result.returncode == 1, result
    errors = [line for line in result.stderr.splitlines() if "error" in line]
    assert len(errors) == 1 and errors[0].startswith("imuscope: error: ") and str(port) in errors[0]
    assert "Traceback" not in result.stderr
