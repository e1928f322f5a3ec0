"""gateway/calibration/live.py driven through the simulator's `calibrate` scenario sample by sample
(no network): finished steps are kept until saved or discarded, every result is on the wire, the
sweep's figures only move forward, Finish refuses a bad sweep with what to do, and several
streams get a calibration device each."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from gateway.calibration import store
from gateway.cli.streams import default_device
from gateway.calibration.apply import Calibration
from gateway.calibration.live import LiveCalibration, steps_unavailable
from gateway.sources.simulator import Simulator
from gateway.sources.simulated import SimulatorSource

RATE_HZ = 100.0


class Run:
    """A LiveCalibration on the calibrate scenario (with iron to find), its broadcasts collected,
    paced by the samples' own time."""

    def __init__(self, tmp_path, seed: int = 1) -> None:
        self.sim = Simulator("calibrate", rate_hz=RATE_HZ, seed=seed, mag_calibrated=False)
        self.samples = self.sim.samples()
        self.sent: list[dict] = []
        self.path = tmp_path / "test.json"
        self.t = 0.0
        self.cal = LiveCalibration("test", self.path, None, self.sent.append, clock=lambda: self.t)

    def feed_until(self, cond, limit_s: float = 200.0) -> None:
        while not cond():
            s = next(self.samples)
            self.t = s.t_s
            assert self.t < limit_s, f"not reached in {limit_s} s of the scenario; last: {self.sent[-1:]}"
            self.cal.observe(s)

    def feed_for(self, seconds: float) -> None:
        end = self.t + seconds
        self.feed_until(lambda: self.t >= end)

    def ask(self, action: str, step: str | None = None) -> dict:
        req = {"type": "calibrate", "action": action}
        if step is not None:
            req["step"] = step
        return self.cal.handle(req)


def test_a_finished_gyro_survives_a_cancelled_accel_step_and_is_saved(tmp_path):
    run = Run(tmp_path)
    assert run.ask("start", "all")["type"] == "ack"
    run.feed_until(lambda: "gyro" in run.cal.finished)
    assert run.cal.session.phase == "accel"
    last = run.sent[-1]
    assert last["results"]["gyro"]["offset_radps"] == pytest.approx(list(run.sim.gyro_offset_radps), abs=5e-4)
    assert "gyro finished" in last["message"] and last["step"] == "accel"
    run.feed_for(1.0)
    assert run.ask("cancel")["type"] == "ack"
    assert run.sent[-1]["state"] == "idle" and "kept" in run.sent[-1]["message"]
    assert run.sent[-1]["results"]["gyro"] is not None
    reply = run.ask("save")
    assert reply["type"] == "ack" and reply["path"] == str(run.path)
    saved = store.load(run.path)
    assert saved.gyro_offset_radps == pytest.approx(run.sim.gyro_offset_radps, abs=5e-4)
    assert saved.accel_offset_mps2 is None and saved.mag_hard_iron_uT is None
    last = run.sent[-1]
    assert last["saved_path"] == str(run.path) and str(run.path) in last["message"]
    assert last["results"] == {"gyro": None, "accel": None, "mag": None}  # saved: nothing unsaved is left
    assert run.ask("save")["detail"].startswith("nothing to save")


def test_gyro_then_a_cancelled_mag_sweep_still_saves_the_gyro(tmp_path):
    run = Run(tmp_path)
    run.ask("start", "gyro")
    run.feed_until(lambda: run.cal.state == "done")
    assert run.sent[-1]["step"] is None and "save" in run.sent[-1]["message"]
    assert "done" not in run.sent[-1]["message"]
    run.ask("start", "mag")
    run.feed_for(2.0)
    run.ask("cancel")
    assert run.ask("save")["type"] == "ack"
    assert store.load(run.path).gyro_offset_radps is not None


def test_the_whole_flow_saves_the_simulators_constants_and_shows_every_result(tmp_path):
    run = Run(tmp_path)
    run.ask("start", "all")
    run.feed_until(lambda: run.cal.state == "done")
    sim = run.sim
    accel_msgs = [m for m in run.sent if m.get("accel")]
    assert accel_msgs and {"faces_done", "next_face", "next_hint"} <= set(accel_msgs[0]["accel"])
    # the board lay flat through the gyro step: +z counts already when the accelerometer step begins
    assert accel_msgs[0]["accel"]["faces_done"] == ["+z"] and accel_msgs[0]["accel"]["next_face"] == "-z"
    assert len(accel_msgs[-1]["accel"]["faces_done"]) == 5  # the sixth completes the step
    sweep = [m for m in run.sent if m["step"] == "mag"]
    gaps = [m["quality"]["gaps_pct"] for m in sweep]
    progress = [m["progress"] for m in sweep]
    assert gaps[0] == 100.0 and gaps[-1] <= 10.0
    assert all(b <= a for a, b in zip(gaps, gaps[1:])), "the gap figure went backwards"
    assert all(b >= a for a, b in zip(progress, progress[1:])), "the progress went backwards"
    clouds = [m for m in sweep if "points" in m]
    assert all(len(m["missing"]) == round(m["quality"]["gaps_pct"]) for m in sweep)
    assert clouds
    assert all(set(m) >= {"hard_iron_uT", "field_uT"} and "radius_uT" not in m for m in clouds)
    full = clouds[-1]
    assert full["field_uT"] == pytest.approx(50.0, rel=0.05)
    assert set(full["quality"]) == {"gaps_pct", "spread_pct", "wobble_pct", "fit_error_pct", "field_uT"}
    done = run.sent[-1]
    json.dumps(done, allow_nan=False)
    r = done["results"]
    assert np.allclose(r["accel"]["offset_mps2"], sim.accel_offset_mps2, atol=0.01)
    assert np.allclose(r["accel"]["scale"], 1.0, atol=0.002)
    assert np.allclose(r["mag"]["hard_iron_uT"], sim.mag_hard_iron_uT, atol=0.5)
    assert r["mag"]["field_uT"] == pytest.approx(50.0, rel=0.02) and r["mag"]["quality"]["ok"]
    assert len(r["mag"]["soft_iron"]) == 3
    assert run.ask("save")["type"] == "ack"
    saved = store.load(run.path)
    assert np.allclose(saved.accel_offset_mps2, sim.accel_offset_mps2, atol=0.01)
    assert np.allclose(saved.mag_hard_iron_uT, sim.mag_hard_iron_uT, atol=0.5)
    assert np.allclose(saved.gyro_offset_radps, sim.gyro_offset_radps, atol=5e-4)
    # the field's dip, measured through the fit: with the norm, the reference a filter starts from
    assert saved.mag_dip_deg == pytest.approx(sim.sensors.mag_inclination_deg, abs=1.5)


def test_a_sweep_that_sees_only_a_still_board_covers_nothing(tmp_path):
    from gateway.calibration.mag_ellipsoid import MagSweep
    sweep = MagSweep()
    for s in Simulator("rest", rate_hz=RATE_HZ, seed=2, mag_calibrated=False).samples(10.0):
        sweep.add(s.mag_uT)
    assert sweep.count <= 10 and sweep.gaps_pct() == 100.0 and sweep.progress() < 0.2


@pytest.mark.slow
def test_finish_refuses_a_partial_sweep_with_what_to_do_and_the_sweep_goes_on(tmp_path):
    run = Run(tmp_path)
    run.ask("start", "mag")
    run.feed_until(lambda: run.cal.session.mag.count >= 80 and run.cal.session.mag.gaps_pct() > 40)
    reply = run.ask("finish")
    assert reply["type"] == "error" and "What to do" in reply["detail"] and "red patches" in reply["detail"]
    assert run.cal.state == "running" and run.cal.session.phase == "mag"
    assert "cannot finish yet" in run.sent[-1]["message"]
    run.feed_until(lambda: run.cal.state == "done")
    assert run.sent[-1]["results"]["mag"]["quality"]["ok"]


def test_a_failed_fit_quality_carries_advice():
    from gateway.calibration.mag_ellipsoid import MagFit, quality
    rng = np.random.default_rng(3)
    d = rng.standard_normal((300, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d = d[d[:, 2] > 0]  # half a sphere, of a field no Earth has
    q = quality(d * 90.0, MagFit((0.0, 0.0, 0.0), ((1, 0, 0), (0, 1, 0), (0, 0, 1)), 90.0))
    assert not q["ok"] and len(q["advice"]) == 3  # gaps, wobble, the field
    assert any("magnets" in a for a in q["advice"]) and any("missing orientations" in a for a in q["advice"])


def test_the_simulator_says_which_steps_need_a_real_board(tmp_path):
    motion = steps_unavailable(SimulatorSource("motion", RATE_HZ))
    assert set(motion) == {"accel", "mag"} and all("real board" in v and "sim:calibrate" in v for v in motion.values())
    assert steps_unavailable(SimulatorSource("calibrate", RATE_HZ)) == {}


def test_several_streams_get_a_device_name_each():
    src = SimulatorSource("rest", RATE_HZ)
    assert default_device(src) == "sim-rest"
    assert default_device(src, "sim-2") == "sim-2"


def test_each_simulated_stream_has_its_own_calibration_device(gateway_process):
    g = gateway_process("--source", "sim:rest", "--source", "sim:calibrate")
    out = g.stop()
    devices = re.findall(r"calibration of device '([^']+)'", out)
    assert devices == ["sim-rest", "sim-calibrate"], out


def test_two_streams_of_one_scenario_are_told_apart_by_their_stream_names(gateway_process):
    g = gateway_process("--source", "a=sim:rest", "--source", "b=sim:rest", "--source", "sim:motion")
    out = g.stop()
    assert re.findall(r"calibration of device '([^']+)'", out) == ["a", "b", "sim-motion"], out


def test_a_calibration_saved_on_one_scenario_is_not_applied_to_another(gateway_process, tmp_path, monkeypatch):
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path))
    cal = Calibration(device="sim-calibrate", created_unix_s=1798110000.0)
    cal.set_gyro_offset((0.01, 0.02, 0.03))
    store.save(cal)
    out = gateway_process("--source", "sim:rest").stop()
    assert "calibration of device 'sim-rest': none (uncalibrated)" in out, out
    out = gateway_process("--source", "sim:calibrate").stop()
    assert "calibration of device 'sim-calibrate' (saved 2026-12-24 11:00 UTC): gyro" in out, out


def test_none_for_this_run_keeps_the_file_and_saved_brings_it_back(tmp_path):
    cal = Calibration(device="d")
    cal.set_gyro_offset((0.01, 0.02, 0.03))
    sent: list[dict] = []
    live = LiveCalibration("d", tmp_path / "d.json", cal, sent.append)
    assert live.applied_calibration() is cal
    assert live.handle({"type": "calibrate", "action": "use", "calibration": "none"})["type"] == "ack"
    assert live.applied_calibration() is None and live.calibration is cal
    assert sent[-1]["applied"] is False and sent[-1]["summary"] is None and sent[-1]["stored"]["device"] == "d"
    assert "none (uncalibrated)" in live.describe()
    assert live.handle({"type": "calibrate", "action": "use", "calibration": "saved"})["type"] == "ack"
    assert live.applied_calibration() is cal and sent[-1]["applied"] is True
    assert live.handle({"type": "calibrate", "action": "use", "calibration": "x"})["type"] == "error"
    empty = LiveCalibration("e", None, None, sent.append)
    assert "no saved calibration" in empty.handle({"type": "calibrate", "action": "use", "calibration": "saved"})["detail"]


def test_a_finished_step_is_applied_at_once_and_discard_goes_back_to_the_stored_one(tmp_path):
    """Finished means calibrated for this run (the header says so), before any save."""
    run = Run(tmp_path)
    stored = Calibration(device="test", created_unix_s=1798110000.0)
    run.cal = LiveCalibration("test", run.path, stored, run.sent.append, clock=lambda: run.t)
    told = []
    run.cal.on_applied = lambda: told.append(run.cal.applied_calibration())
    assert run.cal.applied_calibration() is stored
    run.ask("start", "gyro")
    run.feed_until(lambda: run.cal.state == "done")
    applied = run.cal.applied_calibration()
    assert told and told[-1] is applied and not run.path.exists()  # not saved, applied all the same
    assert applied.gyro_offset_radps == pytest.approx(run.sim.gyro_offset_radps, abs=5e-4)
    assert applied.created_unix_s > stored.created_unix_s  # made now
    last = run.sent[-1]
    assert last["summary"]["gyro"] is True and last["stored"]["gyro"] is False
    assert "applied to this run; save to keep them" in last["message"]
    assert run.ask("discard")["type"] == "ack"
    assert run.cal.applied_calibration() is stored and told[-1] is stored
    assert run.sent[-1]["summary"]["gyro"] is False
