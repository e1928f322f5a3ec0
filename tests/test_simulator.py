"""Tests for gateway.sources.simulator: determinism, physics consistency, sensor model, scenarios."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gateway import quaternion_np as QN
from gateway.sample import ImuSample
from gateway.sources.simulator import (
    G_MPS2,
    SCENARIOS,
    SensorModel,
    SimChunk,
    Simulator,
    quat_multiply,
    quat_rotate,
    quat_rotate_inverse,
    simulate,
)

UP = np.array([0.0, 0.0, 1.0])


def to_scipy(q_wxyz: np.ndarray) -> Rotation:
    """The one place where w,x,y,z becomes scipy's x,y,z,w."""
    q = np.asarray(q_wxyz, dtype=float)
    return Rotation.from_quat(q[..., [1, 2, 3, 0]])


def chunk_bytes(c: SimChunk) -> bytes:
    return b"".join(
        getattr(c, f.name).tobytes() for f in dataclasses.fields(SimChunk) if f.name != "seq0"
    )


def rest_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index ranges where mask is True."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


@pytest.fixture(scope="module")
def motion60() -> SimChunk:
    return simulate("motion", 60.0, seed=1)


# ---------------------------------------------------------------- quaternion helpers (gateway/quaternion_np.py)


def test_the_simulator_uses_the_numpy_quaternion_kit():
    assert (quat_multiply, quat_rotate, quat_rotate_inverse) == (QN.multiply, QN.rotate, QN.rotate_inverse)


def test_quaternion_helpers_match_scipy():
    rng = np.random.default_rng(0)
    q = rng.standard_normal((50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    p = rng.standard_normal((50, 4))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    v = rng.standard_normal((50, 3))
    r = to_scipy(q)
    np.testing.assert_allclose(quat_rotate(q, v), r.apply(v), atol=1e-12)
    np.testing.assert_allclose(quat_rotate_inverse(q, v), r.inv().apply(v), atol=1e-12)
    # scipy composition: (r_p * r_q).apply(v) == r_p.apply(r_q.apply(v)) == p (x) q
    pq = quat_multiply(p, q)
    np.testing.assert_allclose(quat_rotate(pq, v), (to_scipy(p) * r).apply(v), atol=1e-12)


# ---------------------------------------------------------------- construction


def test_default_rate_is_100hz():
    sim = Simulator()
    assert sim.rate_hz == 100.0
    assert sim.scenario == "motion"
    c = simulate("rest", 1.0)
    assert len(c) == 100
    np.testing.assert_allclose(np.diff(c.t_s), 0.01)


def test_unknown_scenario_names_valid_ones():
    with pytest.raises(ValueError) as err:
        Simulator("walk")
    for name in SCENARIOS:
        assert name in str(err.value)


@pytest.mark.parametrize("rate", [0, -5.0, math.nan, math.inf])
def test_bad_rate_rejected(rate):
    with pytest.raises(ValueError, match="rate_hz"):
        Simulator("rest", rate_hz=rate)


def test_scenarios_listed():
    assert set(SCENARIOS) >= {"rest", "motion", "bumps"}


# ---------------------------------------------------------------- determinism / streaming


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_same_seed_same_bytes_different_seed_differs(scenario):
    a = simulate(scenario, 20.0, seed=7)
    b = simulate(scenario, 20.0, seed=7)
    c = simulate(scenario, 20.0, seed=8)
    assert chunk_bytes(a) == chunk_bytes(b)
    assert not np.array_equal(a.accel_mps2, c.accel_mps2)
    assert not np.array_equal(a.gyro_radps, c.gyro_radps)


def test_noise_depends_on_seed():
    """Not only the device constants: the noise stream itself is seeded."""
    no_offsets = dataclasses.replace(SensorModel(), gyro_offset_max_radps=0.0, accel_offset_max_mps2=0.0)
    a = simulate("rest", 5.0, seed=1, sensors=no_offsets)
    b = simulate("rest", 5.0, seed=2, sensors=no_offsets)
    assert not np.array_equal(a.gyro_radps, b.gyro_radps)
    assert not np.array_equal(a.mag_uT - a.mag_uT.mean(0), b.mag_uT - b.mag_uT.mean(0))


def test_samples_equal_simulate_exactly():
    sim = Simulator("bumps", rate_hz=100.0, seed=3)
    whole = sim.simulate(30.0)
    recs = list(sim.samples(30.0))
    assert len(recs) == len(whole) == 3000
    assert all(isinstance(r, ImuSample) for r in recs)
    assert [r.seq for r in recs] == list(range(3000))
    assert all(r.quat is None for r in recs)  # the ground truth stays out of the stream
    assert np.array_equal(np.array([r.t_s for r in recs]), whole.t_s)
    assert np.array_equal(np.array([r.accel_mps2 for r in recs]), whole.accel_mps2)
    assert np.array_equal(np.array([r.gyro_radps for r in recs]), whole.gyro_radps)
    assert np.array_equal(np.array([r.mag_uT for r in recs]), whole.mag_uT)
    assert all(r.t_s == r.seq / 100.0 for r in recs)


def test_duration_only_truncates():
    sim = Simulator("bumps", seed=5)
    long = sim.simulate(40.0)
    short = sim.simulate(17.37)
    assert len(short) == 1737
    for f in dataclasses.fields(SimChunk):
        if f.name != "seq0":
            assert np.array_equal(getattr(short, f.name), getattr(long, f.name)[: len(short)])


def test_endless_stream_is_lazy_and_bounded():
    sim = Simulator("bumps", rate_hz=200.0, seed=2)
    seq = 0
    for c in itertools.islice(sim.chunks(), 300):  # ~15 min of data
        assert c.seq0 == seq
        assert 0 < len(c) <= 4 * 200 + 1
        seq += len(c)
    assert seq > 200 * 600
    first = next(sim.samples())
    assert first.seq == 0 and first.t_s == 0.0


def test_bumps_share_rotation_and_noise_with_motion():
    """Same seed: bumps = motion + linear acceleration (ideal sensors: exactly R^T a_lin)."""
    m = simulate("motion", 30.0, seed=4, sensors=SensorModel.ideal())
    b = simulate("bumps", 30.0, seed=4, sensors=SensorModel.ideal())
    assert np.array_equal(m.quat_true, b.quat_true)
    assert np.array_equal(m.gyro_radps, b.gyro_radps)
    np.testing.assert_allclose(
        b.accel_mps2 - m.accel_mps2, quat_rotate_inverse(b.quat_true, b.lin_accel_mps2), atol=1e-9
    )


# ---------------------------------------------------------------- physics consistency


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["motion", "bumps"])
def test_integrated_gyro_reproduces_truth(scenario):
    """Noiseless gyro minus its known offset, integrated (q_dot = 0.5 q (x) w_body), follows quat_true."""
    sensors = dataclasses.replace(SensorModel.ideal(), gyro_offset_max_radps=math.radians(3.0))
    sim = Simulator(scenario, rate_hz=200.0, seed=11, sensors=sensors)
    c = sim.simulate(60.0)
    assert np.linalg.norm(sim.gyro_offset_radps) > 0
    w = c.gyro_radps - sim.gyro_offset_radps
    dt = 1.0 / sim.rate_hz
    w_mid = 0.5 * (w[1:] + w[:-1])  # the axis is fixed within a move: trapezoid + exp is near exact
    rot = to_scipy(c.quat_true[0])
    steps = Rotation.from_rotvec(w_mid * dt)
    est = [rot]
    for k in range(len(steps)):
        rot = rot * steps[k]  # body-frame increment: q (x) exp(w dt / 2)
        est.append(rot)
    est_q = Rotation.concatenate(est)
    err_deg = np.degrees((est_q.inv() * to_scipy(c.quat_true)).magnitude())
    assert np.degrees(np.abs(w).max()) > 30  # there was real motion
    assert err_deg.max() < 0.01


def test_quat_true_is_unit(motion60):
    np.testing.assert_allclose(np.linalg.norm(motion60.quat_true, axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("scenario", [s for s in SCENARIOS if s != "vibration"])  # (shaken: never at rest)
def test_accel_at_rest_is_gravity_up(scenario):
    c = simulate(scenario, 30.0, seed=6)
    rest = c.at_rest
    assert rest.sum() > 500
    a = c.accel_mps2[rest]
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), G_MPS2, atol=0.05 * G_MPS2)
    up_sensor = to_scipy(c.quat_true[rest]).inv().apply(UP)
    cosang = np.sum(a * up_sensor, axis=1) / np.linalg.norm(a, axis=1)
    assert np.degrees(np.arccos(np.clip(cosang, -1, 1))).max() < 3.0


def test_accel_is_specific_force_in_sensor_frame():
    c = simulate("bumps", 30.0, seed=6, sensors=SensorModel.ideal())
    expected = to_scipy(c.quat_true).inv().apply(c.lin_accel_mps2 + G_MPS2 * UP)
    np.testing.assert_allclose(c.accel_mps2, expected, atol=1e-9)


def test_flat_identity_reads_plus_g_on_z():
    sim = Simulator("rest", sensors=SensorModel.ideal())
    sim._start_quat = np.array([1.0, 0.0, 0.0, 0.0])  # force flat, facing east
    c = sim.simulate(0.1)
    np.testing.assert_allclose(c.accel_mps2, np.tile([0.0, 0.0, G_MPS2], (10, 1)), atol=1e-12)
    np.testing.assert_allclose(c.mag_uT, np.tile([0.0, 25.0, -50.0 * math.sin(math.radians(60))], (10, 1)), atol=1e-12)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_mag_norm_and_inclination(scenario):
    c = simulate(scenario, 30.0, seed=9)
    m_world = to_scipy(c.quat_true).apply(c.mag_uT)
    # the held value is up to one mag period old: check rows with a fresh reading
    m_world = m_world[c.mag_new]
    norm = np.linalg.norm(m_world, axis=1)
    np.testing.assert_allclose(norm, 50.0, atol=2.0)
    angle_to_up = np.degrees(np.arccos(m_world[:, 2] / norm))
    inclination = angle_to_up - 90.0
    assert abs(np.mean(inclination) - 60.0) < 0.2
    assert np.abs(inclination - 60.0).max() < 3.0
    # declination 0: the horizontal part points north
    assert abs(np.mean(m_world[:, 0])) < 0.2 and np.mean(m_world[:, 1]) > 24.0


def test_mag_world_field():
    sim = Simulator()
    b = sim.mag_field_world_uT
    np.testing.assert_allclose(b, [0.0, 50 * math.cos(math.radians(60)), -50 * math.sin(math.radians(60))], atol=1e-12)


# ---------------------------------------------------------------- sensor model


def test_quantized_to_whole_lsbs(motion60):
    s = SensorModel()

    def assert_integer(x):
        assert np.abs(x - np.round(x)).max() < 1e-6

    assert_integer(motion60.accel_mps2 / s.accel_lsb_mps2)
    assert_integer(motion60.gyro_radps / s.gyro_lsb_radps)
    assert_integer(motion60.mag_uT[:, :2] / s.mag_lsb_xy_uT)
    assert_integer(motion60.mag_uT[:, 2] / s.mag_lsb_z_uT)
    # and not trivially: the z axis is not on the x/y grid
    z_counts = motion60.mag_uT[:, 2] / s.mag_lsb_xy_uT
    assert np.abs(z_counts - np.round(z_counts)).max() > 0.1


def test_datasheet_figures_in_defaults():
    s = SensorModel()
    assert s.accel_lsb_mps2 == pytest.approx(1e-3 * 9.80665)
    assert math.degrees(s.gyro_lsb_radps) == pytest.approx(8.75e-3)
    assert math.degrees(s.gyro_noise_density_radps_rthz) == pytest.approx(0.011)
    assert math.degrees(s.gyro_range_radps) == pytest.approx(245.0)
    assert s.mag_lsb_xy_uT == pytest.approx(100 / 1100) and s.mag_lsb_z_uT == pytest.approx(100 / 980)
    assert s.mag_field_uT == 50.0 and s.mag_inclination_deg == 60.0
    assert s.accel_range_mps2 == pytest.approx(2 * 9.80665)


def test_gyro_offset_bounded_and_seen_at_rest():
    sensors = SensorModel()
    for seed in range(1, 6):
        sim = Simulator("motion", seed=seed)
        off = sim.gyro_offset_radps
        assert np.all(np.abs(off) <= sensors.gyro_offset_max_radps)
        assert np.linalg.norm(off) > math.radians(0.1)
        c = sim.simulate(40.0)
        mean_rest = c.gyro_radps[c.at_rest].mean(axis=0)
        np.testing.assert_allclose(mean_rest, off, atol=math.radians(0.01))
    assert not np.allclose(Simulator(seed=1).gyro_offset_radps, Simulator(seed=2).gyro_offset_radps)


def test_accel_offset_bounded_and_seen_at_rest():
    sim = Simulator("rest", seed=12)
    off = sim.accel_offset_mps2
    assert np.all(np.abs(off) <= SensorModel().accel_offset_max_mps2)
    assert np.linalg.norm(off) > 1e-3 * G_MPS2
    c = sim.simulate(60.0)
    residual = c.accel_mps2 - quat_rotate_inverse(c.quat_true, G_MPS2 * UP)
    np.testing.assert_allclose(residual.mean(axis=0), off, atol=0.3e-3 * G_MPS2)


def test_noise_levels_at_rest():
    s = SensorModel()
    c = simulate("rest", 60.0, rate_hz=100.0, seed=13)
    gyro_std = c.gyro_radps.std(axis=0)
    np.testing.assert_allclose(gyro_std, s.gyro_noise_rms_radps(100.0), rtol=0.1)
    assert math.degrees(s.gyro_noise_rms_radps(100.0)) == pytest.approx(0.011 * math.sqrt(50))
    np.testing.assert_allclose(c.accel_mps2.std(axis=0), s.accel_noise_mps2, rtol=0.1)
    np.testing.assert_allclose(c.mag_uT[c.mag_new].std(axis=0), s.mag_noise_uT, rtol=0.15)


def test_mag_sample_and_hold_at_75hz():
    c = simulate("motion", 20.0, rate_hz=100.0, seed=1)
    assert c.mag_new.mean() == pytest.approx(0.75, abs=0.01)
    held = ~c.mag_new
    assert held.any()
    idx = np.flatnonzero(held)
    assert np.array_equal(c.mag_uT[idx], c.mag_uT[idx - 1])
    # new readings do change (noise): consecutive fresh values differ
    fresh = c.mag_uT[c.mag_new]
    assert np.mean(np.any(np.diff(fresh, axis=0) != 0, axis=1)) > 0.9


def test_mag_every_sample_when_its_rate_is_higher():
    sensors = dataclasses.replace(SensorModel(), mag_rate_hz=220.0)
    c = simulate("rest", 2.0, rate_hz=100.0, sensors=sensors)
    assert c.mag_new.all()


def test_saturation_at_full_scale():
    sensors = dataclasses.replace(SensorModel(), gyro_offset_max_radps=math.radians(1000.0))
    sim = Simulator("rest", sensors=sensors, seed=1)
    axis = int(np.argmax(np.abs(sim.gyro_offset_radps)))
    assert abs(sim.gyro_offset_radps[axis]) > math.radians(245.0)
    c = sim.simulate(1.0)
    assert np.abs(c.gyro_radps).max() <= math.radians(245.0) + 1e-12
    np.testing.assert_allclose(np.abs(c.gyro_radps[:, axis]), math.radians(245.0))  # pinned at full scale


def test_uncalibrated_magnetometer_hard_and_soft_iron():
    ideal = SensorModel.ideal()
    cal = Simulator("motion", seed=21, sensors=ideal)
    unc = Simulator("motion", seed=21, sensors=ideal, mag_calibrated=False)
    assert np.array_equal(cal.mag_hard_iron_uT, np.zeros(3))
    h, soft = unc.mag_hard_iron_uT, unc.mag_soft_iron
    assert 10.0 <= np.linalg.norm(h) <= 100.0  # tens of uT
    assert np.allclose(soft, soft.T) and 0 < np.abs(soft - np.eye(3)).max() <= 0.05
    a, b = cal.simulate(30.0), unc.simulate(30.0)
    np.testing.assert_allclose(b.mag_uT, a.mag_uT @ soft.T + h, atol=1e-9)
    # the raw norm now depends on orientation; the calibrated one does not
    assert np.ptp(np.linalg.norm(b.mag_uT, axis=1)) > 10.0
    assert np.ptp(np.linalg.norm(a.mag_uT, axis=1)) < 1e-9
    # other sensors unchanged by the option
    assert np.array_equal(a.accel_mps2, b.accel_mps2) and np.array_equal(a.gyro_radps, b.gyro_radps)


# ---------------------------------------------------------------- scenarios


def test_rest_is_still():
    c = simulate("rest", 30.0, seed=3)
    assert c.at_rest.all()
    assert np.array_equal(c.quat_true, np.tile(c.quat_true[0], (len(c), 1)))
    assert not c.lin_accel_mps2.any()
    tilt_deg = math.degrees(math.acos(float(to_scipy(c.quat_true[0]).apply(UP) @ UP)))
    assert tilt_deg <= 10.0 + 1e-9  # flat-ish start


def test_motion_returns_to_start_and_rests(motion60):
    c = motion60
    ang = QN.angle_between_deg(c.quat_true, c.quat_true[0])
    assert ang.max() > 30.0  # it moved
    away = np.flatnonzero(ang > 10.0)
    back = np.flatnonzero((ang < 1.0) & (np.arange(len(c)) > away[0]))
    assert back.size > 0, "never returned to the start orientation"
    assert c.at_rest[back].any()  # and rested there
    runs = rest_runs(c.at_rest)
    lengths = [(b - a) / 100.0 for a, b in runs]
    assert len(runs) >= 5 and min(lengths) >= 1.99 and max(lengths) <= 4.01
    # rests are really still
    for a, b in runs:
        assert np.array_equal(c.quat_true[a:b], np.tile(c.quat_true[a], (b - a, 1)))
    assert not c.lin_accel_mps2.any()


@pytest.mark.parametrize("seed", range(1, 9))
def test_motion_returns_within_60s_for_many_seeds(seed):
    c = simulate("motion", 60.0, seed=seed, sensors=SensorModel.ideal())
    ang = QN.angle_between_deg(c.quat_true, c.quat_true[0])
    first_away = np.argmax(ang > 10.0)
    assert ang[first_away] > 10.0
    assert (ang[first_away:] < 1.0).any()


def test_motion_rates_within_gyro_range(motion60):
    peak = np.abs(motion60.gyro_radps).max()
    assert math.radians(30.0) < peak < math.radians(245.0)


def test_bumps_have_linear_acceleration_also_at_rotation_rest():
    c = simulate("bumps", 60.0, seed=1)
    m = simulate("motion", 60.0, seed=1)
    lin = np.linalg.norm(c.lin_accel_mps2, axis=1)
    assert lin.max() > 1.0 and lin.max() <= 6.0 + 1e-9
    assert (lin > 0).mean() > 0.02
    rot_rest = m.at_rest  # same rotation plan
    assert (rot_rest & (lin > 1.0)).any()  # bumps also hit rest phases
    assert not c.at_rest[lin > 0].any()  # and those rows are not "at rest"
    # the accelerometer lies about "up" during bumps
    a = c.accel_mps2
    up_sensor = quat_rotate_inverse(c.quat_true, UP)
    err = np.degrees(np.arccos(np.clip(np.sum(a * up_sensor, 1) / np.linalg.norm(a, axis=1), -1, 1)))
    assert err[lin > 3.0].max() > 10.0
    # zero net velocity change per bump: the integral of the pulse train vanishes between bumps
    v = np.cumsum(c.lin_accel_mps2, axis=0) / 100.0
    assert np.abs(v[lin == 0]).max() < 1e-9


def test_the_vibration_scenario_is_rest_with_one_tone_in_the_accelerometer_and_gyro():
    from scipy.signal import welch

    from gateway.sources.simulator import VIBRATION_HZ
    shaken, still = simulate("vibration", 20, rate_hz=200, seed=2), simulate("rest", 20, rate_hz=200, seed=2)
    assert np.array_equal(shaken.quat_true, still.quat_true)  # the rocking is far too small to turn it
    assert not shaken.at_rest.any()
    for x in (shaken.accel_mps2[:, 2], shaken.gyro_radps[:, 0]):
        f, p = welch(x, fs=200, nperseg=1024)
        peak = f[np.argmax(p[4:]) + 4]
        assert abs(peak - VIBRATION_HZ) <= f[1] and p.max() > 100 * np.median(p)
