"""LiveCalibration (gateway/calibration/live.py): a calibration run from the dashboard's messages,
fed the raw samples the pipeline sees; what it publishes, keeps, saves and discards."""

from __future__ import annotations

import json

import pytest

from gateway.calibration import store, synthetic
from gateway.calibration.apply import Calibration
from gateway.calibration.live import LiveCalibration, steps_unavailable, wire_summary
from gateway.sample import ImuSample
from gateway.sources.simulator import Simulator


@pytest.fixture
def published():
    return []


@pytest.fixture
def live(tmp_path, published):
    return LiveCalibration("test", tmp_path / "test.json", None, published.append)


@pytest.fixture(scope="module")
def session_samples():
    sim, samples = synthetic.calibration_session(seed=4)
    return sim, samples


def still_samples(seconds=4.0):
    """A still board's raw samples (the simulator's rest scenario)."""
    return list(Simulator("rest", rate_hz=100.0, seed=5).samples(seconds))


def test_a_gyro_step_finishes_on_a_still_board_and_save_writes_it(live, published, tmp_path):
    sim = Simulator("rest", rate_hz=100.0, seed=5)
    ack = live.handle({"action": "start", "step": "gyro"})
    assert ack == {"type": "ack", "request": "calibrate", "action": "start", "steps": ["gyro"]}
    assert published[-1]["state"] == "running" and published[-1]["step"] == "gyro"
    for s in sim.samples(4.0):
        live.observe(s)
        if live.state == "done":
            break
    assert live.state == "done" and list(live.finished) == ["gyro"]
    done = published[-1]
    assert done["state"] == "done" and done["progress"] == 1.0 and "save to keep" in done["message"]
    assert done["results"]["gyro"]["offset_radps"] == pytest.approx(list(sim.gyro_offset_radps), abs=2e-3)
    assert not (tmp_path / "test.json").exists()  # nothing written before save
    ack = live.handle({"action": "save"})
    assert ack["action"] == "save" and ack["path"] == str(tmp_path / "test.json")
    saved = store.load(tmp_path / "test.json")
    assert saved.parts == ["gyro"] and live.calibration.parts == ["gyro"] and live.finished == {}
    assert published[-1]["summary"]["gyro"] is True and published[-1]["saved_path"] == str(tmp_path / "test.json")
    json.dumps(published, allow_nan=False)


def test_status_messages_are_rate_limited(live, published):
    live.handle({"action": "start", "step": "accel"})
    before = len(published)
    for s in still_samples(1.0):  # 100 samples in far less than 0.1 s of wall time
        live.observe(s)
    assert len(published) - before <= 2


def test_the_whole_procedure_from_a_synthetic_session(live, published, session_samples):
    sim, samples = session_samples
    live.handle({"action": "start", "step": "all"})
    phases = []
    for s in samples:
        live.observe(s)
        if published[-1]["step"] not in phases and published[-1]["step"] is not None:
            phases.append(published[-1]["step"])
        if live.state != "running":
            break
    if live.state == "running":  # the sweep's samples ran out before its own end: finish it
        assert live.handle({"action": "finish"})["type"] == "ack"
    assert phases == ["gyro", "accel", "mag"]
    assert live.state == "done" and set(live.finished) == {"gyro", "accel", "mag"}
    mag = published[-1]["results"]["mag"]
    assert mag["hard_iron_uT"] == pytest.approx(list(sim.mag_hard_iron_uT), abs=3.0)


def test_cancel_keeps_the_finished_steps_and_discard_drops_them(live, published):
    live.handle({"action": "start", "step": "gyro"})
    for s in still_samples():
        live.observe(s)
    live.handle({"action": "start", "step": "accel"})
    assert live.handle({"action": "cancel"}) == {"type": "ack", "request": "calibrate", "action": "cancel"}
    assert live.state == "idle" and "accelerometer step cancelled" in published[-1]["message"]
    assert "kept (not saved yet): gyro" in published[-1]["message"]
    assert published[-1]["results"]["gyro"] is not None
    assert live.handle({"action": "discard"})["action"] == "discard"
    assert live.finished == {} and published[-1]["results"]["gyro"] is None
    assert "discarded: gyro" in published[-1]["message"]


@pytest.mark.parametrize("request_, detail", [
    ({"action": "start", "step": "wobble"}, "unknown calibration step 'wobble'"),
    ({"action": "finish"}, "no magnetometer sweep is running"),
    ({"action": "save"}, "nothing to save"),
    ({"action": "explode"}, 'calibrate needs "action"'),
    ({}, 'calibrate needs "action"'),
])
def test_bad_requests_are_answered_with_an_error(live, request_, detail):
    reply = live.handle(request_)
    assert reply["type"] == "error" and reply["error"] == "calibration" and detail in reply["detail"]


def test_samples_without_raw_sensors_are_ignored_and_the_last_second_starts_a_step(live, published):
    live.observe(still_samples(0.1)[0])  # idle: nothing is published; the sample is kept for a step's start
    assert published == []
    live.handle({"action": "start", "step": "gyro"})
    assert live.session.samples == 1
    n = len(published)
    live.observe(ImuSample(t_s=0.0, quat=(1.0, 0.0, 0.0, 0.0)))
    assert len(published) == n and live.session.samples == 1


def test_the_simulator_says_which_steps_it_cannot_do():
    class Sim:  # what a source declares (gateway/sources/base.py Source.simulated_scenario)
        kind = "sim"
        simulated_scenario = "motion"

    class FirmwareSim:
        kind = "firmware-sim"
        simulated_scenario = "calibrate"

    class Board:
        kind = "serial"
        simulated_scenario = None

    unavailable = steps_unavailable(Sim())
    assert set(unavailable) == {"accel", "mag"} and "sim:calibrate" in unavailable["accel"]
    assert steps_unavailable(FirmwareSim()) == {}  # its calibrate scenario does hold the faces
    FirmwareSim.simulated_scenario = "rest"
    assert "firmware-sim:calibrate" in steps_unavailable(FirmwareSim())["mag"]
    assert steps_unavailable(Board()) == {}  # a real board: every step


def test_a_step_the_source_cannot_do_still_starts_and_says_so(tmp_path, published):
    live = LiveCalibration("test", tmp_path / "t.json", None, published.append, {"accel": "needs a real board"})
    assert live.handle({"action": "start", "step": "accel"})["type"] == "ack"
    assert "accelerometer needs a real board" in published[-1]["message"]


def test_load_reads_an_existing_file_and_the_summary_shows_it(tmp_path, published):
    path = tmp_path / "dev.json"
    store.save(Calibration(device="dev", gyro_offset_radps=(0.01, 0.0, 0.0), alignment="+y-x+z"), path)
    live = LiveCalibration.load("dev", path, published.append)
    summary = wire_summary(live.calibration)
    assert summary["gyro"] is True and summary["accel"] is False and summary["mounting"] == "+y-x+z"
    assert wire_summary(None) is None
    assert LiveCalibration.load("dev", tmp_path / "absent.json", published.append).calibration is None
