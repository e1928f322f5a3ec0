"""The complementary filter on the simulator (the thesis's scenarios), against gyro-only."""

import math

import numpy as np
import pytest

from gateway import quaternion as Q
from gateway.filters import (ComplementaryFilter, ComplementaryParams, GyroIntegrationFilter, make_filter,
                             run_over_arrays)
from gateway.sources.simulator import Simulator, simulate

SEED = 3


def errors(estimates, truth, metric):
    return np.array([metric(tuple(e), tuple(t)) for e, t in zip(estimates, truth)])


def run(f, chunk):
    return run_over_arrays(f, chunk.t_s, chunk.gyro_radps, chunk.accel_mps2)


@pytest.fixture(scope="module")
def rest_150s():
    return simulate("rest", duration_s=150.0, rate_hz=100.0, seed=SEED)


@pytest.fixture(scope="module")
def motion_120s():
    return simulate("motion", duration_s=120.0, rate_hz=100.0, seed=SEED)


def test_at_rest_150s_inclination_stays_within_1deg_while_gyro_only_drifts(rest_150s):
    filtered = errors(run(ComplementaryFilter(), rest_150s), rest_150s.quat_true, Q.inclination_error_deg)
    gyro_only = errors(run(GyroIntegrationFilter(), rest_150s), rest_150s.quat_true, Q.angle_between_deg)
    assert filtered.max() < 1.0
    # a few deg/s of zero-rate offset, integrated (the angle wraps at 180 deg: look at the worst)
    assert gyro_only.max() > 30.0
    assert gyro_only[3000] > 20 * filtered[3000]  # at 30 s


def test_at_rest_heading_holds_once_the_bias_is_learned(rest_150s):
    f = ComplementaryFilter()
    est = run(f, rest_150s)
    heading_drift = Q.angle_between_deg(tuple(est[1000]), tuple(est[-1]))  # from t = 10 s to 150 s
    assert heading_drift < 1.0
    true_offset = Simulator("rest", 100.0, seed=SEED).gyro_offset_radps
    assert np.allclose(f.bias_radps, true_offset, atol=math.radians(0.05))


def test_moved_and_put_back_it_returns_while_gyro_only_does_not(motion_120s):
    c = motion_120s
    start = c.quat_true[0]
    back = np.array([Q.angle_between_deg(tuple(q), tuple(start)) < 0.5 for q in c.quat_true])
    # samples 2 s into a rest phase at the start orientation, after having moved away from it
    moved_away = np.maximum.accumulate(~back)
    rest_run = np.zeros(len(c.t_s), int)
    for i in range(1, len(c.t_s)):
        rest_run[i] = rest_run[i - 1] + 1 if (c.at_rest[i] and back[i]) else 0
    returned = np.flatnonzero(moved_away & (rest_run >= 200))
    assert len(returned) > 100, "the scenario should return to its start at least once"
    filtered = errors(run(ComplementaryFilter(), c)[returned], c.quat_true[returned], Q.inclination_error_deg)
    gyro_only = errors(run(GyroIntegrationFilter(), c)[returned], c.quat_true[returned], Q.inclination_error_deg)
    assert filtered.max() < 1.5
    assert np.median(gyro_only) > 5.0


@pytest.mark.slow
def test_uncalibrated_gyro_offset_still_converges(motion_120s):
    """Nobody calibrates the gyro: the rest-time bias estimate takes the offset out."""
    c = motion_120s
    true_offset = Simulator("motion", 100.0, seed=SEED).gyro_offset_radps
    assert np.linalg.norm(np.degrees(true_offset)) > 1.0  # the scenario really has an offset
    with_bias = ComplementaryFilter()
    without_bias = ComplementaryFilter(ComplementaryParams(estimate_bias=False))
    err_with = errors(run(with_bias, c), c.quat_true, Q.inclination_error_deg)
    err_without = errors(run(without_bias, c), c.quat_true, Q.inclination_error_deg)
    last_30s = slice(-3000, None)
    assert np.sqrt(np.mean(err_with[last_30s] ** 2)) < 1.0
    assert np.allclose(with_bias.bias_radps, true_offset, atol=math.radians(0.1))
    assert np.sqrt(np.mean(err_without[last_30s] ** 2)) > 2 * np.sqrt(np.mean(err_with[last_30s] ** 2))


def test_wrong_start_converges_within_seconds():
    c = simulate("rest", duration_s=10.0, rate_hz=100.0, seed=SEED)
    f = ComplementaryFilter()
    f.update(float(c.t_s[0]), tuple(c.gyro_radps[0]), tuple(c.accel_mps2[0]))
    f.q = Q.from_axis_angle((1.0, 0.0, 0.0), math.radians(40))  # knocked 40 deg off after the first sample
    est = run_over_arrays(f, c.t_s[1:], c.gyro_radps[1:], c.accel_mps2[1:])
    err = errors(est, c.quat_true[1:], Q.inclination_error_deg)
    assert err[0] > 25
    assert err[300] < 2.0  # 3 s later (start-up gain, then 1 / gain time constant)


def test_gain_sets_the_tilt_time_constant():
    """Without the accelerometer low-pass, a tilt error decays as exp(-gain t), whatever the sample rate."""
    for rate in (100.0, 400.0):
        c = simulate("rest", duration_s=12.0, rate_hz=rate, seed=SEED)
        f = ComplementaryFilter(ComplementaryParams(gain_per_s=0.5, startup_s=0.0, accel_lowpass_s=0.0))
        f.update(float(c.t_s[0]), tuple(c.gyro_radps[0]), tuple(c.accel_mps2[0]))
        f.bias_radps = tuple(Simulator("rest", rate, seed=SEED).gyro_offset_radps)
        f.params = ComplementaryParams(gain_per_s=0.5, startup_s=0.0, estimate_bias=False, accel_lowpass_s=0.0)
        f.q = Q.multiply(Q.from_axis_angle((0.0, 1.0, 0.0), math.radians(10)), f.q)
        est = run_over_arrays(f, c.t_s[1:], c.gyro_radps[1:], c.accel_mps2[1:])
        err = errors(est, c.quat_true[1:], Q.inclination_error_deg)
        two_s = int(2 * rate)
        assert err[two_s] == pytest.approx(10 * math.exp(-1.0), abs=0.8)


def test_make_filter_names():
    assert make_filter("complementary").name == "complementary"
    assert make_filter("gyro").name == "gyro"
    with pytest.raises(ValueError, match="choose one of: complementary, gyro"):
        make_filter("kalman")


def test_gaps_and_repeated_timestamps_do_not_integrate():
    f = GyroIntegrationFilter()
    f.update(0.0, (0.0, 0.0, 1.0), (0.0, 0.0, 9.81))
    q0 = f.q
    assert f.update(0.0, (0.0, 0.0, 1.0), (0.0, 0.0, 9.81)) == q0  # same time: no step
    assert f.update(5.0, (0.0, 0.0, 1.0), (0.0, 0.0, 9.81)) == q0  # 5 s gap: not integrated
    q = f.update(5.01, (0.0, 0.0, 1.0), (0.0, 0.0, 9.81))
    assert math.degrees(Q.yaw_rad(q)) == pytest.approx(math.degrees(0.01), abs=1e-9)


def _turn_about_up(times_s, rate_radps):
    """VQF fed a level board turning about up at rate_radps, at the given sample times: its yaw, deg."""
    f = make_filter("vqf")
    for t in times_s:
        q = f.update(t, (0.0, 0.0, rate_radps), (0.0, 0.0, 9.80665), None)
    return math.degrees(Q.yaw_rad(q))


def test_vqf_takes_its_sample_time_from_the_steady_steps_not_the_first_one():
    # The real firmware's first two frames after boot are 3.164 ms apart, then 5 ms (BROAD through the
    # firmware found it): told the first step, VQF counted every gyro step at 63 % of the turn.
    times = [0.00186] + [0.005024 + 0.005 * i for i in range(400)]  # 2 s at 200 Hz after the short step
    rate = math.radians(20.0)
    yaw = _turn_about_up(times, rate)
    assert yaw == pytest.approx(20.0 * (times[-1] - times[0]), abs=0.2)


def test_vqf_follows_a_rate_change_of_the_board():
    # 200 Hz for 2 s, then the board is told SET_ODR 400 Hz: VQF is rebuilt at the new sample time
    # (state carried over), so the turn keeps its true size.
    times = [0.005 * i for i in range(400)] + [2.0 + 0.0025 * (i + 1) for i in range(800)]
    yaw = _turn_about_up(times, math.radians(10.0))
    assert yaw == pytest.approx(10.0 * times[-1], abs=0.3)
