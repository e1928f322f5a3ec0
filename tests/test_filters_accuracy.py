"""Every orientation filter against ground truth: the simulator and a few BROAD recordings.

Thresholds come from measurements (benchmarks/accuracy.py), with margin; see each test.
"""

import math

import numpy as np
import pytest

from benchmarks.accuracy import quat_errors_deg, rmse
from benchmarks.broad_data import BroadDataMissing, load_broad, trial_path
from gateway import quaternion as Q
from gateway.filters import FILTERS, ComplementaryFilter, ComplementaryParams, VQFFilter, make_filter, run_over_arrays
from gateway.sources.simulator import simulate

SEED = 3
FUSING = ("complementary", "vqf", "fusion")  # the filters with a 9D mode


@pytest.fixture(scope="module")
def motion():
    return simulate("motion", duration_s=60.0, rate_hz=100.0, seed=SEED, mag_calibrated=True)


@pytest.fixture(scope="module")
def bumps():
    return simulate("bumps", duration_s=60.0, rate_hz=100.0, seed=SEED, mag_calibrated=True)


def sim_rmse(est, chunk, skip_s=5.0):
    """(total, heading, inclination) RMSE in degrees after skip_s."""
    return rmse(quat_errors_deg(est, chunk.quat_true), chunk.t_s >= skip_s)


def feed(f, chunk, lo, hi, mag=True):
    for i in range(lo, hi):
        f.update(float(chunk.t_s[i]), tuple(chunk.gyro_radps[i]), tuple(chunk.accel_mps2[i]),
                 tuple(chunk.mag_uT[i]) if mag else None)
    return f.health()


# --------------------------------------------------------------------------- 6D / 9D modes


@pytest.mark.parametrize("name", FUSING)
def test_mode_follows_the_magnetometer_and_none_is_no_new_reading(name, motion):
    f = make_filter(name)
    # (VQF accepts a magnetic reference only after some motion: it reports 6D for the first ~10 s)
    assert feed(f, motion, 0, 3000)["mode"] == "9D"
    # the firmware sends None between magnetometer readings: one sample without is still 9D
    assert feed(f, motion, 3000, 3001, mag=False)["mode"] == "9D"
    assert feed(f, motion, 3001, 3003, mag=True)["mode"] == "9D"
    assert feed(f, motion, 3003, 3030, mag=False)["mode"] == "9D"  # 0.27 s: recent enough
    assert feed(f, motion, 3030, 3100, mag=False)["mode"] == "6D"  # > 0.5 s without
    assert feed(f, motion, 3100, 3200, mag=True)["mode"] == "9D"  # and back


@pytest.mark.parametrize("name", FUSING)
def test_without_magnetometer_it_runs_6d(name, motion):
    f = make_filter(name)
    h = feed(f, motion, 0, 500, mag=False)
    assert h["mode"] == "6D"
    assert set(h) >= {"mode", "at_rest", "accel_rejected", "mag_disturbed", "gyro_bias_radps"}
    assert len(h["gyro_bias_radps"]) == 3 and all(isinstance(b, float) for b in h["gyro_bias_radps"])


def test_uncalibrated_magnetometer_is_rejected_by_complementary():
    """Hard iron makes the field's norm change with orientation: the filter notices and holds 6D."""
    c = simulate("motion", duration_s=60.0, rate_hz=100.0, seed=SEED, mag_calibrated=False)
    f = ComplementaryFilter()
    modes = []
    for i in range(len(c.t_s)):
        f.update(float(c.t_s[i]), tuple(c.gyro_radps[i]), tuple(c.accel_mps2[i]), tuple(c.mag_uT[i]))
        modes.append(f.health()["mode"] == "9D")
    assert np.mean(modes[1000:]) < 0.6


# --------------------------------------------------------------------------- complementary


def test_complementary_magnetometer_brings_the_heading_back(motion):
    """Knocked 60 deg off in heading, the tilt-compensated field turns it back with time constant
    1 / mag_gain_per_s (0.1 /s here -> 10 s; the default 0.02 /s is slower)."""
    c = motion
    p = ComplementaryParams(mag_gain_per_s=0.1)
    f = ComplementaryFilter(p)
    est = run_over_arrays(f, c.t_s[:500], c.gyro_radps[:500], c.accel_mps2[:500], c.mag_uT[:500])
    f.q = Q.multiply(Q.yaw_rotation(math.radians(60.0)), f.q)
    est = run_over_arrays(f, c.t_s[500:], c.gyro_radps[500:], c.accel_mps2[500:], c.mag_uT[500:])
    heading = quat_errors_deg(est, c.quat_true[500:])[:, 1]
    assert heading[0] > 55
    tau_samples = int(100 / p.mag_gain_per_s)
    assert heading[tau_samples] < 60 * math.exp(-1) + 3
    assert heading[4 * tau_samples] < 3.0
    six_d = run_over_arrays(ComplementaryFilter(), c.t_s, c.gyro_radps, c.accel_mps2)
    nine_d = run_over_arrays(ComplementaryFilter(), c.t_s, c.gyro_radps, c.accel_mps2, c.mag_uT)
    assert sim_rmse(nine_d, c)[1] < 2.0 < sim_rmse(six_d, c)[1]


def test_complementary_gating_rejects_linear_acceleration(bumps):
    """With norm gating on, the bumps (2-6 m/s^2) are flagged and mostly kept out of the tilt."""
    c = bumps
    gated = ComplementaryFilter(ComplementaryParams(accel_norm_tolerance_mps2=1.0, accel_reject_deg=5.0))
    flags = []
    for i in range(len(c.t_s)):
        gated.update(float(c.t_s[i]), tuple(c.gyro_radps[i]), tuple(c.accel_mps2[i]), tuple(c.mag_uT[i]))
        flags.append(gated.health()["accel_rejected"])
    flags = np.array(flags)
    strong = np.linalg.norm(c.lin_accel_mps2, axis=1) > 2.0
    quiet = np.linalg.norm(c.lin_accel_mps2, axis=1) == 0.0
    assert flags[strong].mean() > 0.7
    assert flags[quiet & (c.t_s > 2.0)].mean() < 0.05


# --------------------------------------------------------------------------- library wrappers


def test_vqf_wrapper_matches_the_ground_truth_convention(motion):
    """w, x, y, z, sensor -> ENU: no conversion needed; measured 0.9 / 0.75 / 0.57 deg on 150 s."""
    total, heading, incl = sim_rmse(run_over_arrays(VQFFilter(), motion.t_s, motion.gyro_radps,
                                                    motion.accel_mps2, motion.mag_uT), motion)
    assert total < 3.0 and incl < 2.0


def test_vqf_batch_matches_per_sample(motion):
    c = motion
    per_sample = run_over_arrays(VQFFilter(), c.t_s, c.gyro_radps, c.accel_mps2, c.mag_uT)
    batch = VQFFilter().run_batch(c.t_s, c.gyro_radps, c.accel_mps2, c.mag_uT)
    err = quat_errors_deg(batch, per_sample)[:, 0]
    assert np.percentile(err[200:], 99) < 0.5


def test_fusion_wrapper_frame_is_enu(motion):
    """Fusion defaults to NWU (a 90 deg heading error); the wrapper sets ENU. Measured 4.5 / 3.9 / 2.3."""
    total, heading, incl = sim_rmse(run_over_arrays(make_filter("fusion"), motion.t_s, motion.gyro_radps,
                                                    motion.accel_mps2, motion.mag_uT), motion)
    assert heading < 8.0 and incl < 4.0


# --------------------------------------------------------------------------- every filter


@pytest.mark.parametrize("name", list(FILTERS))
def test_unit_deterministic_and_robust(name, motion):
    c = motion
    n = 600
    a = run_over_arrays(make_filter(name), c.t_s[:n], c.gyro_radps[:n], c.accel_mps2[:n], c.mag_uT[:n])
    b = run_over_arrays(make_filter(name), c.t_s[:n], c.gyro_radps[:n], c.accel_mps2[:n], c.mag_uT[:n])
    assert np.array_equal(a, b)
    assert np.allclose(np.linalg.norm(a, axis=1), 1.0, atol=1e-9)
    f = make_filter(name)
    g, acc, m = (0.01, -0.02, 0.03), (0.1, 0.2, 9.8), (20.0, 5.0, -40.0)
    qs = [f.update(0.0, g, acc, m), f.update(0.01, g, acc, None), f.update(0.02, g, (0.0, 0.0, 0.0), m),
          f.update(0.03, g, (0.0, 0.0, 0.0), None), f.update(1e6, g, acc, m), f.update(1e6 + 0.01, g, acc, m),
          f.update(1e6 + 0.02, (0.0, 0.0, 0.0), acc, (0.0, 0.0, 0.0))]
    for q in qs:
        assert len(q) == 4 and abs(Q.norm(q) - 1.0) < 1e-9
    import json
    json.dumps(f.health())
    json.dumps(f.describe())


# --------------------------------------------------------------------------- BROAD regression

# Per-trial RMSE (deg) as measured with the default parameters: (total 9D, inclination 9D,
# inclination 6D); the limits add ~25 % + 0.2 deg. Measured:
#   02 slow rotation:       complementary 1.15 0.59 0.59 | vqf 1.38 0.43 0.43 | fusion 1.37 0.41 0.41
#   16 fast translation:    complementary 8.06 5.35 5.35 | vqf 0.74 0.54 0.54 | fusion 27.8 25.6 25.6
#   30 stationary magnet C: complementary 11.0 6.49 6.49 | vqf 2.57 1.25 1.25 | fusion 17.9 9.93 9.95
BROAD_LIMITS = {
    "complementary": {"02_undisturbed_slow_rotation_B": (1.6, 0.9, 0.9),
                      "16_undisturbed_fast_translation_B": (10.0, 6.9, 6.9),
                      "30_disturbed_stationary_magnet_C": (14.0, 8.3, 8.3)},
    "vqf": {"02_undisturbed_slow_rotation_B": (1.9, 0.75, 0.75),
            "16_undisturbed_fast_translation_B": (1.1, 0.9, 0.9),
            "30_disturbed_stationary_magnet_C": (3.4, 1.8, 1.8)},
    "fusion": {"02_undisturbed_slow_rotation_B": (1.9, 0.75, 0.75),
               "16_undisturbed_fast_translation_B": (35.0, 32.0, 32.0),
               "30_disturbed_stationary_magnet_C": (23.0, 13.0, 13.0)},
}
TRIALS = list(BROAD_LIMITS["vqf"])


def broad_trial(name: str) -> dict:
    """The trial's arrays; without the data, a failure of one line: where to get it and how to check it."""
    try:
        return load_broad(trial_path(name))
    except BroadDataMissing as exc:
        missing = str(exc)
    pytest.fail(missing, pytrace=False)


@pytest.mark.slow
@pytest.mark.parametrize("name", FUSING)
@pytest.mark.parametrize("trial", TRIALS)
def test_broad_accuracy_regression(name, trial):
    d = broad_trial(trial)
    limits = BROAD_LIMITS[name][trial]
    r9 = rmse(quat_errors_deg(run_over_arrays(make_filter(name), d["t"], d["gyr"], d["acc"], d["mag"]), d["truth"]),
              d["mask"])
    r6 = rmse(quat_errors_deg(run_over_arrays(make_filter(name), d["t"], d["gyr"], d["acc"]), d["truth"]), d["mask"])
    assert r9[0] < limits[0] and r9[2] < limits[1] and r6[2] < limits[2], (r9, r6)
