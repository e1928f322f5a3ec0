"""RestDetector (gateway/filters/rest_detector.py): still for a whole window, and only then; the mean gyro at rest."""

import math

import numpy as np
import pytest

from gateway.filters.rest_detector import RestDetector, RestParams

RATE_HZ = 100.0
DT = 1.0 / RATE_HZ
OFFSET = (0.01, -0.02, 0.005)  # a zero-rate offset, rad/s
GRAVITY = (0.0, 0.0, 9.81)


def still(det, seconds, gyro=OFFSET, accel=GRAVITY, noise=0.0, rng=None):
    flags = []
    for _ in range(int(round(seconds * RATE_HZ))):
        g = gyro if not noise else tuple(np.add(gyro, rng.normal(0, noise, 3)))
        flags.append(det.update(DT, g, accel))
    return flags


def test_rest_needs_a_whole_window_and_gives_the_offset():
    det = RestDetector(RestParams(window_s=1.0))
    flags = still(det, 2.0)
    first = flags.index(True)
    assert 98 <= first <= 100  # one second of samples (span within 1 % of the window)
    assert all(flags[first:]) and det.at_rest
    assert det.gyro_mean_radps == pytest.approx(OFFSET, abs=1e-12)


def test_noise_below_the_limits_is_rest_but_a_turn_is_not():
    rng = np.random.default_rng(1)
    det = RestDetector()
    assert still(det, 1.5, noise=math.radians(0.16), rng=rng)[-1]  # the L3GD20H's noise at 400 Hz
    turning = still(det, 1.5, gyro=(0.0, 0.0, math.radians(20.0)))  # steady, but far above any offset
    assert not turning[-1] and not det.at_rest
    assert det.gyro_mean_radps == pytest.approx(OFFSET, abs=1e-3)  # kept from the last rest


def test_a_shake_ends_rest_at_once_and_rest_returns_a_window_later():
    det = RestDetector()
    assert still(det, 1.2)[-1]
    assert not det.update(DT, (1.0, 0.0, 0.0), GRAVITY)  # one jolt of the gyro
    after = still(det, 1.2)
    assert not any(after[:95]) and after[-1]
    assert still(det, 0.1)[-1]
    assert not det.update(DT, OFFSET, (5.0, 0.0, 9.81))  # and one of the accelerometer


def test_reset_forgets_the_window():
    det = RestDetector()
    still(det, 1.5)
    det.reset()
    assert not det.at_rest and det.gyro_mean_radps == (0.0, 0.0, 0.0)
    assert not det.update(DT, OFFSET, GRAVITY)


def test_after_a_long_shaky_run_the_window_is_exact_again():
    """Running sums over 30,000 updates of large readings (they are recomputed now and then):
    a still second afterwards is rest, and its mean gyro is the offset."""
    det = RestDetector()
    rng = np.random.default_rng(2)
    for _ in range(30_000):
        det.update(DT, tuple(rng.normal(0, 5, 3)), tuple(rng.normal(0, 100, 3)))
    assert not det.at_rest
    assert still(det, 1.2)[-1]
    assert det.gyro_mean_radps == pytest.approx(OFFSET, abs=1e-9)
