"""Calibration: fits against the simulator's true constants, quality figures, mounting, apply(), store."""

from __future__ import annotations

import json
import math
import os
import warnings
from pathlib import Path

import numpy as np
import pytest

from gateway.calibration import (ALIGNMENTS, Calibration, CalibrationError, CalibrationSession,
                                 GyroOffsetEstimator, MagSweep, SixPositionCollector, SphereRegions,
                                 alignment_matrix, alignment_name, fit_ellipsoid, solve_six_position, store)
from gateway.calibration import synthetic
from gateway.calibration.mounting import matrix_to_quaternion
from gateway.quaternion import rotate, to_euler_deg
from gateway.sample import ImuSample
from gateway.sources.simulator import G_MPS2, Simulator

MG = G_MPS2 / 1000.0


def sweep_readings(seed: int, targets: int = 60, rate_hz: float = 100.0):
    sim = Simulator("rest", rate_hz=rate_hz, seed=seed, mag_calibrated=False)
    rng = np.random.default_rng(seed)
    q = synthetic.path(synthetic.sweep_targets(rng, targets), rate_hz, hold_s=0.0, move_s=1.5)
    samples = synthetic.measure(sim, q, rate_hz, rng)
    return sim, np.array([s.mag_uT for s in samples])


def normalized(m: np.ndarray) -> np.ndarray:
    return m / np.cbrt(np.linalg.det(m))


@pytest.fixture(scope="module")
def session_run():
    sim, samples = synthetic.calibration_session(seed=2, accel_scale=(1.01, 0.99, 1.005), sweep_targets_n=60)
    session = CalibrationSession()
    statuses = [session.feed(s) for s in samples]
    assert session.done, statuses[-1]
    return sim, samples, session, statuses


# ------------------------------------------------------------------ magnetometer


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_ellipsoid_fit_recovers_the_simulators_hard_and_soft_iron(seed):
    sim, m = sweep_readings(seed)
    fit = fit_ellipsoid(m[::4])
    assert np.abs(np.array(fit.hard_iron_uT) - sim.mag_hard_iron_uT).max() < 1.0
    # W = S^-1 up to the overall gain (normalized to det 1)
    w = np.array(fit.soft_iron)
    assert np.allclose(w, w.T)
    assert abs(np.linalg.det(w) - 1.0) < 1e-9
    assert np.abs(w - normalized(np.linalg.inv(sim.mag_soft_iron))).max() < 0.01
    q = fit.quality
    assert q["spread_pct"] < 2.0 and q["fit_error_pct"] < 2.0
    assert q["uncorrected_spread_pct"] > 10.0
    assert q["gaps_pct"] < 15.0 and q["ok"], q
    assert 25.0 < q["field_uT"] < 65.0
    corrected = fit.correct(m)
    mags = np.linalg.norm(corrected, axis=1)
    assert np.std(mags) / np.mean(mags) < 0.02


def test_half_sweep_is_flagged():
    sim, m = sweep_readings(4)
    half = m[(m - sim.mag_hard_iron_uT)[:, 2] > 0]
    fit = fit_ellipsoid(half[::3])
    assert fit.quality["gaps_pct"] > 40.0
    assert not fit.quality["ok"]
    assert any("gaps" in p for p in fit.quality["problems"])
    with pytest.raises(CalibrationError, match="not good enough"):
        fit.require_good()


def test_too_few_or_degenerate_points_give_clear_errors():
    _, m = sweep_readings(1)
    with pytest.raises(CalibrationError, match="need at least 50"):
        fit_ellipsoid(m[:20])
    with pytest.raises(CalibrationError, match="did not turn"):
        fit_ellipsoid(np.tile([10.0, 20.0, 30.0], (100, 3 // 3)).reshape(-1, 3))
    rng = np.random.default_rng(0)
    flat = np.column_stack([rng.normal(0, 30, 200), rng.normal(0, 30, 200), np.zeros(200)])
    with pytest.raises(CalibrationError, match="ellipsoid"):
        fit_ellipsoid(flat)


def test_sphere_regions_are_equal_area_and_consistent():
    r = SphereRegions(100)
    assert sum(r.counts) == 100 and len(r.centres) == 100
    assert np.allclose(np.linalg.norm(r.centres, axis=1), 1.0)
    assert sorted(r.index(r.centres).tolist()) == list(range(100))
    d = np.random.default_rng(1).standard_normal((400_000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    share = np.bincount(r.index(d), minlength=100) / len(d)
    assert np.abs(share - 0.01).max() < 0.0007


@pytest.mark.slow
def test_mag_sweep_is_bounded_and_reports_missing_regions():
    sim, m = sweep_readings(5, targets=80)
    sweep = MagSweep()
    progress = []
    half = len(m) // 3
    for x in m[:half]:
        sweep.add(tuple(x))
    missing_early = sweep.missing_regions()
    assert missing_early and all(abs(np.linalg.norm(v) - 1.0) < 1e-9 for v in missing_early)
    for x in m[half:]:
        sweep.add(tuple(x))
        progress.append(sweep.progress())
    assert sweep.count <= 600
    assert len(sweep.points()) == sweep.count and all(len(p) == 3 for p in sweep.points())
    assert len(sweep.missing_regions()) < len(missing_early)
    assert sweep.done and progress[-1] == 1.0
    assert len(sweep.missing_regions()) <= 10
    fit = sweep.solve()
    assert np.abs(np.array(fit.hard_iron_uT) - sim.mag_hard_iron_uT).max() < 1.0
    status = sweep.report(include_points=True)
    json.dumps(status)
    assert len(status["points_uT"]) == sweep.count


def test_mag_sweep_ignores_held_repeats():
    sweep = MagSweep()
    sweep.add((40.0, 0.0, 0.0))
    assert sweep.add((-40.0, 0.0, 0.0))
    assert not sweep.add((-40.0, 0.0, 0.0))
    assert not sweep.add(None)


# ------------------------------------------------------------------ accelerometer


def _six_faces(seed: int, scale, tilt_deg: float = 5.0):
    sim = Simulator("rest", seed=seed)
    rng = np.random.default_rng(seed)
    targets = synthetic.six_position_targets(rng, tilt_deg)
    q = synthetic.path([sim.start_quat] + targets, 100.0, hold_s=2.5, move_s=1.5)
    return sim, synthetic.measure(sim, q, 100.0, rng, accel_scale=scale)


@pytest.mark.parametrize("seed", [1, 7])
def test_six_position_recovers_offsets_and_scales(seed):
    scale = (1.012, 0.991, 1.004)
    sim, samples = _six_faces(seed, scale)
    c = SixPositionCollector()
    completed = [f for f in (c.update(s) for s in samples) if f]
    assert sorted(completed) == sorted(["+x", "-x", "+y", "-y", "+z", "-z"]) and c.done
    fit = c.solve()
    assert np.abs(np.array(fit.offset_mps2) - sim.accel_offset_mps2).max() < 2 * MG
    assert np.abs(np.array(fit.scale) - scale).max() < 0.002
    assert fit.quality["max_face_tilt_deg"] < 10.5  # faces 5 deg off; the start pose (+z) up to 10


def test_six_position_tells_what_is_missing():
    sim, samples = _six_faces(3, (1, 1, 1))
    c = SixPositionCollector()
    for s in samples[: int(len(samples) * 0.35)]:
        c.update(s)
    assert 0 < len(c.faces) < 6
    assert c.missing()[0] in c.message() and "still to do" in c.message() or "hold it still" in c.message()
    with pytest.raises(CalibrationError, match="faces missing"):
        c.solve()


def test_full_matrix_fit_with_extra_poses():
    sim = Simulator("rest", seed=11)
    rng = np.random.default_rng(11)
    faces = synthetic.six_position_targets(rng, 3.0)
    extra = list(synthetic.random_quaternions(6, rng))
    q = synthetic.path([sim.start_quat] + faces + extra, 100.0, hold_s=2.5, move_s=1.5)
    samples = synthetic.measure(sim, q, 100.0, rng, accel_scale=(1.01, 1.0, 0.99))
    c = SixPositionCollector()
    for s in samples:
        c.update(s)
    assert c.done and len(c.extra) >= 3
    fit = c.solve(full=True)
    assert fit.matrix is not None and fit.quality["poses"] >= 9
    assert fit.quality["residual_rms_mg"] < 3.0
    assert np.abs(np.array(fit.offset_mps2) - sim.accel_offset_mps2).max() < 4 * MG


def test_solve_refuses_mixed_up_faces():
    g = G_MPS2
    faces = {"+x": np.array([g, 0, 0]), "-x": np.array([-g, 0, 0]), "+y": np.array([0, g, 0]),
             "-y": np.array([0, -g, 0]), "+z": np.array([0, 0, -g]), "-z": np.array([0, 0, g])}
    with pytest.raises(CalibrationError, match="implausible scale"):
        solve_six_position(faces)


# ------------------------------------------------------------------ gyro


def test_gyro_offset_at_start_and_at_each_rest():
    sim = Simulator("motion", seed=3)
    est = GyroOffsetEstimator()
    chunk = sim.simulate(30.0)
    assert est.offset_radps is None
    history = []
    for t, a, g in zip(chunk.t_s.tolist(), chunk.accel_mps2.tolist(), chunk.gyro_radps.tolist()):
        est.update(ImuSample(t, tuple(a), tuple(g)))
        history.append(est.offset_radps)
    assert history[50] is None  # not yet a second of rest
    assert est.rest_periods >= 3
    err = np.degrees(np.abs(np.array(est.offset_radps) - sim.gyro_offset_radps)).max()
    assert err < 0.05
    json.dumps(est.report())


# ------------------------------------------------------------------ mounting


def test_24_alignments_are_distinct_proper_rotations_and_round_trip():
    assert len(ALIGNMENTS) == 24
    mats = {np.array(m).tobytes() for m in ALIGNMENTS.values()}
    assert len(mats) == 24
    for name, m in ALIGNMENTS.items():
        r = np.array(m, dtype=float)
        assert np.allclose(r @ r.T, np.eye(3)) and round(np.linalg.det(r)) == 1
        assert alignment_name(m) == name
        assert alignment_matrix(name) == m
        q = matrix_to_quaternion(m)
        for v in np.eye(3):
            assert np.allclose(rotate(q, tuple(v)), r @ v, atol=1e-12)
    assert alignment_matrix("x-zy") == ALIGNMENTS["+x-z+y"]
    assert ALIGNMENTS["+x+y+z"] == ((1, 0, 0), (0, 1, 0), (0, 0, 1))
    assert ALIGNMENTS["+y-x+z"] == ((0, 1, 0), (-1, 0, 0), (0, 0, 1))


@pytest.mark.parametrize("bad", ["+y+x+z", "+x+x+z", "xy", "+a+b+c", "", "+x+y+z+x"])
def test_bad_alignment_names_are_refused(bad):
    with pytest.raises(CalibrationError):
        alignment_matrix(bad)


def test_mirror_matrix_is_refused():
    with pytest.raises(CalibrationError, match="24"):
        alignment_name([[0, 1, 0], [1, 0, 0], [0, 0, 1]])


# ------------------------------------------------------------------ apply


def test_apply_makes_rest_readings_consistent(session_run):
    sim, samples, session, _ = session_run
    cal = session.result()
    assert cal.parts == ["gyro", "accel", "mag"]
    field = cal.mag_field_uT
    rest = samples[: 150]  # the start: still
    for s in rest + samples[-2000::7]:
        out = cal.apply(s)
        assert abs(math.dist(out.mag_uT, (0, 0, 0)) - field) / field < 0.03
    for s in rest:
        out = cal.apply(s)
        assert abs(math.dist(out.accel_mps2, (0, 0, 0)) - G_MPS2) < 15 * MG
        assert max(abs(v) for v in out.gyro_radps) < math.radians(0.5)


def test_apply_rotates_by_the_mounting(session_run):
    _, samples, session, _ = session_run
    plain = session.result(Calibration(device="a"))
    mounted = session.result(Calibration(device="a", alignment="+y-x+z"))
    r = np.array(ALIGNMENTS["+y-x+z"], dtype=float)
    for s in samples[::997]:
        a, b = plain.apply(s), mounted.apply(s)
        for f in ("accel_mps2", "gyro_radps", "mag_uT"):
            assert np.allclose(r @ np.array(getattr(a, f)), getattr(b, f), atol=1e-12)
        assert b.t_s == s.t_s and b.seq == s.seq


def test_apply_turns_a_fused_quaternion_into_the_object_frame():
    cal = Calibration(device="d", alignment="+z+x+y")
    q_board = (math.cos(0.3), 0.2, math.sin(0.3) * 0.5, 0.1)
    n = math.sqrt(sum(v * v for v in q_board))
    q_board = tuple(v / n for v in q_board)
    out = cal.apply(ImuSample(1.0, quat=q_board))
    r = np.array(ALIGNMENTS["+z+x+y"], dtype=float)
    v_board = np.array([0.3, -0.5, 0.8])
    # the same physical vector, in the world, either way
    assert np.allclose(rotate(q_board, tuple(v_board)), rotate(out.quat, tuple(r @ v_board)), atol=1e-12)
    assert out.accel_mps2 is None and out.mag_uT is None


def test_orient_adds_the_heading_offset():
    cal = Calibration(device="d", heading_offset_deg=30.0)
    q = (math.cos(0.2), 0.0, 0.0, math.sin(0.2))
    yaw0 = to_euler_deg(q)[2]
    assert to_euler_deg(cal.orient(q))[2] == pytest.approx(yaw0 + 30.0)
    assert Calibration(device="d").orient(q) is q


def test_uncalibrated_apply_is_identity():
    s = ImuSample(0.5, (1.0, 2.0, 3.0), (0.1, 0.2, 0.3), (10.0, 20.0, 30.0), seq=7)
    assert Calibration(device="d").apply(s) == s


# ------------------------------------------------------------------ session


def test_session_statuses_are_json_and_walk_the_phases(session_run):
    _, _, session, statuses = session_run
    phases = []
    for st in statuses:
        if not phases or phases[-1] != st["phase"]:
            phases.append(st["phase"])
    assert phases == ["gyro", "accel", "mag", "done"]
    json.dumps(statuses[::500])
    overall = [st["overall"] for st in statuses]
    assert overall[-1] == 1.0 and all(0.0 <= v <= 1.0 for v in overall)
    cloud = session.mag_cloud()
    json.dumps(cloud)
    assert cloud["type"] == "calibration_cloud" and len(cloud["points_uT"]) > 100


def test_session_refuses_unknown_steps():
    with pytest.raises(CalibrationError, match="unknown calibration step"):
        CalibrationSession(["gyro", "compass"])


# ------------------------------------------------------------------ store


def _cal(session_run, device="dev-1", **kw) -> Calibration:
    return session_run[2].result(Calibration(device=device, **kw))


def test_store_round_trip(session_run, tmp_path):
    cal = _cal(session_run, alignment="-x-y+z", heading_offset_deg=12.5)
    path = store.save(cal, directory=tmp_path)
    assert path == tmp_path / "dev-1.json"
    back = store.load_device("dev-1", tmp_path)
    assert back.to_json() == cal.to_json()
    s = session_run[1][1234]
    assert back.apply(s) == cal.apply(s)
    data = json.loads(path.read_text())
    assert data["version"] == 1 and data["mounting"] == {"alignment": "-x-y+z", "heading_offset_deg": 12.5}
    assert set(data["accel"]) >= {"offset_mps2", "scale", "quality"}
    assert set(data["mag"]) >= {"hard_iron_uT", "soft_iron", "field_uT", "quality"}


def test_store_keeps_a_backup_and_leaves_no_temp_files(session_run, tmp_path):
    first = _cal(session_run, heading_offset_deg=1.0)
    second = _cal(session_run, heading_offset_deg=2.0)
    path = store.save(first, directory=tmp_path)
    store.save(second, directory=tmp_path)
    assert store.load(path).heading_offset_deg == 2.0
    assert store.load(store.backup_path(path)).heading_offset_deg == 1.0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dev-1.json", "dev-1.json.1"]


def test_store_write_is_atomic(session_run, tmp_path, monkeypatch):
    path = store.save(_cal(session_run, heading_offset_deg=1.0), directory=tmp_path)
    before = path.read_bytes()
    real_replace = os.replace

    def failing_replace(src, dst):
        if str(dst) == str(path):
            raise OSError(28, "No space left on device")
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(CalibrationError, match="dev-1.json: cannot write"):
        store.save(_cal(session_run, heading_offset_deg=5.0), directory=tmp_path)
    assert path.read_bytes() == before
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


@pytest.mark.parametrize("content, match", [
    ("{not json", "not valid JSON"),
    ('{"hello": 1}', "not an imuscope calibration"),
    ('[1, 2, 3]', "not an imuscope calibration"),
    ('{"version": 99, "device": "x"}', "version 99"),
    ('{"version": 1, "device": "x", "gyro_offset_radps": [1, 2]}', "gyro_offset_radps"),
    ('{"version": 1, "device": "x", "mag": {"hard_iron_uT": [1,2,3], "soft_iron": [[0,0,0],[0,0,0],[0,0,0]]}}',
     "singular"),
    ('{"version": 1, "device": "x", "mounting": {"alignment": "+y+x+z"}}', "mirror"),
])
def test_corrupt_or_foreign_files_give_a_clear_error(tmp_path, content, match):
    path = tmp_path / "x.json"
    path.write_text(content)
    with pytest.raises(CalibrationError, match=match) as info:
        store.load(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


_IDENTITY = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]


@pytest.mark.parametrize("changes, match", [
    # a date no calendar shows: the dashboard's toISOString threw on 1e300 and froze every page
    ({"created_unix_s": 1e300}, "created_unix_s: 1e\\+300 is not a time"),
    ({"created_unix_s": -1.0}, "created_unix_s: -1 is not a time"),
    ({"created_unix_s": 4102444801}, "before 2100"),
    # a huge soft-iron matrix: numpy warned (overflow in det) before the error
    ({"mag": {"hard_iron_uT": [1, 2, 3], "soft_iron": [[1e300, 0, 0], [0, 1e300, 0], [0, 0, 1e300]]}},
     r"mag.soft_iron\[0\]\[0\]: 1e\+300 is not a number"),
    # a quality figure is served to every viewer (hello, config, stats)
    ({"mag": {"hard_iron_uT": [1, 2, 3], "soft_iron": _IDENTITY, "quality": {"gaps_pct": 1e300}}},
     "mag.quality.gaps_pct: 1e\\+300"),
    ({"accel": {"offset_mps2": [0, 0, 0], "scale": [1, 1, 1], "quality": {"poses": -1e7}}}, "accel.quality.poses"),
    ({"mounting": {"alignment": "+x+y+z", "heading_offset_deg": 1e300}}, "mounting.heading_offset_deg"),
])
def test_every_number_of_a_file_is_bounded_and_refused_in_one_line(tmp_path, changes, match):
    path = tmp_path / "x.json"
    path.write_text(json.dumps({"version": 1, "device": "x", **changes}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's warnings are no answer: one line only
        with pytest.raises(CalibrationError, match=match) as info:
            store.load(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_a_file_loaded_keeps_the_protocols_rules_for_what_is_served():
    """The gateway's bound on created_unix_s is the schema's (the dashboard checks the same rule)."""
    from gateway.calibration.apply import CREATED_MAX_UNIX_S
    schema = json.loads((Path(__file__).resolve().parents[1] / "protocol" / "v1" / "messages.schema.json").read_text())
    created = schema["$defs"]["CalibrationSummary"]["properties"]["created_unix_s"]
    assert (created["minimum"], created["maximum"]) == (0, CREATED_MAX_UNIX_S)


def test_a_file_of_another_device_is_refused(session_run, tmp_path):
    path = store.save(_cal(session_run, device="a/b"), directory=tmp_path)
    assert path.name == "a_b.json"
    (tmp_path / "a_c.json").write_bytes(path.read_bytes())
    with pytest.raises(CalibrationError, match="belongs to device 'a/b'"):
        store.load_device("a_c", tmp_path)
    assert store.load_device("nobody", tmp_path) is None


def test_default_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path))
    assert store.default_dir() == tmp_path / "calibration"
    monkeypatch.delenv("IMUSCOPE_CONFIG_DIR")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "xdg"))
    assert store.default_dir() == tmp_path / "xdg" / "imuscope" / "calibration"


def test_device_id_from_info():
    from gateway.decoders.serial_protocol import AccelInfo, GyroInfo, InfoFrame, MagInfo
    info = InfoFrame(1, (1, 0, 0), True, 200, 115200, AccelInfo(0x19, 0x33), GyroInfo(0x6B, 0xD7), MagInfo(0x1E, 0x3C))
    assert store.device_id_from_info(info) == "imu-a33-gd7-m3c"
    assert store.device_id_from_info(info, "9553:034 ab") == "imu-a33-gd7-m3c-sn9553034ab"
    with pytest.raises(CalibrationError):
        store.file_name("..")
