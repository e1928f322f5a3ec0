"""Recording CSV v1: record, then replay the same samples; `gateway filter` one row per row."""

import asyncio
import json
import subprocess
import sys

import pytest
from websockets.asyncio.client import connect

from gateway.outputs.csv_recording import HEADER, CsvRecorder, RecordingError, read_recording
from gateway.sources.simulator import Simulator
from gateway.sources.replay import ReplaySource
from gateway.sources.simulated import SimulatorSource

from conftest import ROOT, timeout_s
from gateway_harness import running_gateway, samples_of


async def _receive(url, count):
    """`count` samples, those of the late joiner's `history` message included."""
    out = []
    async with connect(url) as ws:
        await ws.recv()
        async with asyncio.timeout(timeout_s(20)):
            while len(out) < count:
                message = json.loads(await ws.recv())
                out += message["samples"] if message["type"] == "history" else samples_of(message)
    return out


async def test_record_then_replay_gives_the_same_samples(tmp_path):
    path = tmp_path / "session.csv"
    recorder = CsvRecorder(path)
    async with running_gateway(SimulatorSource("motion", 200.0), recorder=recorder) as gw:
        live = await _receive(gw.url, 300)
    recorder.close()
    rows = list(read_recording(path))
    assert len(rows) >= 300
    # replay it fast, recording what the replay publishes: the same samples, and the same filter
    # on the same samples gives the same orientation
    again = tmp_path / "replayed.csv"
    recorder = CsvRecorder(again)
    async with running_gateway(ReplaySource(str(path), speed=50.0), recorder=recorder) as gw:
        seen = await _receive(gw.url, 5)
        async with asyncio.timeout(timeout_s(20)):
            while gw.source_state != "ended":
                await asyncio.sleep(0.05)
    recorder.close()
    replayed = list(read_recording(again))
    assert len(replayed) == len(rows)
    for (a, qa), (b, qb) in zip(rows, replayed):
        assert (a.t_s, a.accel_mps2, a.gyro_radps, a.mag_uT) == (b.t_s, b.accel_mps2, b.gyro_radps, b.mag_uT)
        assert qa == pytest.approx(qb, abs=1e-12)
    # and what the live viewer saw is what the file holds
    by_t = {s.t_s: (s, q) for s, q in rows}
    for s in live + seen:
        sample, q = by_t[s["t"]]
        assert [s["q"][k] for k in "wxyz"] == pytest.approx(q, abs=1e-6)


def test_round_trip_is_exact_and_flushed_row_by_row(tmp_path):
    path = tmp_path / "exact.csv"
    sim = list(Simulator("bumps", 100.0, seed=5).samples(2.0))
    with CsvRecorder(path) as rec:
        for i, s in enumerate(sim):
            rec.write(s, (1.0, 0.0, 0.0, 0.0))
            if i == 10:  # readable while still open: every row already reached the OS
                assert len(path.read_text().splitlines()) == 12
    back = [s for s, _ in read_recording(path)]
    for a, b in zip(sim, back):
        assert (a.t_s, a.accel_mps2, a.gyro_radps, a.mag_uT) == (b.t_s, b.accel_mps2, b.gyro_radps, b.mag_uT)
    assert path.read_text().splitlines()[0] == HEADER


def test_a_recording_cut_mid_line_keeps_every_complete_row(tmp_path):
    path = tmp_path / "killed.csv"
    path.write_text(HEADER + "\n" + "0.0,0,0,9.8,0,0,0,,,,1,0,0,0\n" + "0.01,0,0,9.8,0,0,0,,,,1,0,0,0\n" + "0.02,0,0,9")
    assert [s.t_s for s, _ in read_recording(path)] == [0.0, 0.01]


def test_existing_recording_is_never_overwritten(tmp_path):
    path = tmp_path / "keep.csv"
    path.write_text("precious\n")
    with pytest.raises(RecordingError, match="already exists"):
        CsvRecorder(path)
    assert path.read_text() == "precious\n"


@pytest.mark.parametrize("content, message", [
    ("a,b,c\n1,2,3\n", "not an imuscope recording"),
    (HEADER + "\n0,1,2\n", "expected 14 columns"),
    (HEADER + "\n0,x,0,9.8,0,0,0,,,,,,,\n", "column ax: not a number"),
    (HEADER + "\n0,nan,0,9.8,0,0,0,,,,,,,\n", "not finite"),
    (HEADER + "\n1,0,0,9.8,0,0,0,,,,,,,\n0.5,0,0,9.8,0,0,0,,,,,,,\n", "time goes backwards"),
    (HEADER + "\n0,0,,9.8,0,0,0,,,,,,,\n", "all filled or all empty"),
    (HEADER + "\n0,,,,,,,,,,,,,\n", "sensor values or a quaternion"),
])
def test_bad_recordings_name_file_line_and_problem(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(RecordingError, match=message) as info:
        list(read_recording(path))
    assert str(path) in str(info.value)


def _gateway(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "gateway", *args], cwd=cwd, capture_output=True, text=True, timeout=timeout_s(60))


@pytest.mark.slow
def test_gateway_filter_writes_one_row_per_input_row(tmp_path):
    src = tmp_path / "in.csv"
    with CsvRecorder(src) as rec:
        for s in Simulator("motion", 100.0, seed=2).samples(5.0):
            rec.write(s, None)
    out = tmp_path / "out.csv"
    result = _gateway("filter", str(src), "-o", str(out))
    assert result.returncode == 0, result.stderr
    lines = out.read_text().splitlines()
    assert lines[0] == "t,qw,qx,qy,qz"
    assert len(lines) - 1 == 500
    t0, *q = (float(v) for v in lines[1].split(","))
    assert t0 == 0.0 and sum(v * v for v in q) == pytest.approx(1.0)
    # the same with the gyro-only filter differs
    out2 = tmp_path / "gyro.csv"
    assert _gateway("filter", str(src), "-o", str(out2), "--filter", "gyro").returncode == 0
    assert out2.read_text() != out.read_text() and len(out2.read_text().splitlines()) == 501
    # an existing output is kept unless --force
    again = _gateway("filter", str(src), "-o", str(out))
    assert again.returncode == 2 and "already exists" in again.stderr and "Traceback" not in again.stderr


def test_gateway_filter_on_a_bad_file_fails_cleanly_and_leaves_no_output(tmp_path):
    src = tmp_path / "bad.csv"
    src.write_text(HEADER + "\n0,0,0,9.8,0,0,0,,,,,,,\n0.01,0,0,oops,0,0,0,,,,,,,\n")
    out = tmp_path / "out.csv"
    result = _gateway("filter", str(src), "-o", str(out))
    assert result.returncode == 2
    assert "bad.csv:3: column az: not a number" in result.stderr and "Traceback" not in result.stderr
    assert not out.exists() and not (tmp_path / "out.csv.partial").exists()


def test_the_fast_array_reader_agrees_with_the_checking_reader(tmp_path):
    from gateway.outputs.csv_recording import read_arrays
    path = tmp_path / "arr.csv"
    with CsvRecorder(path) as rec:
        for s in Simulator("bumps", 100.0, seed=4).samples(3.0):
            rec.write(s, (1.0, 0.0, 0.0, 0.0))
    with open(path, "a") as f:
        f.write("3.0,0,0,9")  # cut short by a kill
    arrays = read_arrays(path)
    rows = list(read_recording(path))
    assert len(arrays.t_s) == len(rows) == 300
    for i, (s, q) in enumerate(rows):
        assert arrays.t_s[i] == s.t_s and tuple(arrays.accel_mps2[i]) == s.accel_mps2
        assert tuple(arrays.gyro_radps[i]) == s.gyro_radps and tuple(arrays.quat[i]) == q
        assert (s.mag_uT is None and all(v != v for v in arrays.mag_uT[i])) or tuple(arrays.mag_uT[i]) == s.mag_uT
    bad = tmp_path / "bad.csv"
    bad.write_text(HEADER + "\n0,0,0,9.8,0,0,0,,,,,,,\n0.01,0,0,oops,0,0,0,,,,,,,\n")
    with pytest.raises(RecordingError, match="bad.csv:3: column az"):
        read_arrays(bad)
