"""Quaternion and frame helpers against scipy's Rotation on random rotations."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gateway import quaternion as Q

RNG = np.random.default_rng(7)
RANDOM = [Q.from_xyzw(r) for r in Rotation.random(200, random_state=11).as_quat()]


def scipy_rot(q):
    return Rotation.from_quat(Q.to_xyzw(q))


def close(a, b, tol=1e-9):
    return np.allclose(a, b, atol=tol)


def same_rotation(a, b, tol=1e-9):
    return close(a, b, tol) or close(a, [-x for x in b], tol)


@pytest.mark.parametrize("q", RANDOM[:50])
def test_rotate_matches_scipy(q):
    v = tuple(RNG.normal(size=3))
    assert close(Q.rotate(q, v), scipy_rot(q).apply(v))
    assert close(Q.rotate_inverse(q, v), scipy_rot(q).inv().apply(v))


def test_multiply_matches_scipy_composition():
    for a, b in zip(RANDOM[::2], RANDOM[1::2]):
        expected = Q.from_xyzw((scipy_rot(a) * scipy_rot(b)).as_quat())
        assert same_rotation(Q.multiply(a, b), expected)


@pytest.mark.parametrize("q", RANDOM)
def test_euler_matches_scipy_intrinsic_zyx(q):
    yaw, pitch, roll = scipy_rot(q).as_euler("ZYX", degrees=True)
    assert close(Q.to_euler_deg(q), (roll, pitch, yaw), 1e-6)
    assert same_rotation(Q.from_euler_deg(roll, pitch, yaw), q, 1e-9)


def test_integrate_body_rate_matches_rotvec():
    for q in RANDOM[:50]:
        omega = RNG.normal(size=3) * 3.0
        dt = 0.01
        expected = scipy_rot(q) * Rotation.from_rotvec(omega * dt)
        assert same_rotation(Q.integrate_body_rate(q, tuple(omega), dt), Q.from_xyzw(expected.as_quat()))


def test_angle_and_error_metrics():
    for a, b in zip(RANDOM[::2], RANDOM[1::2]):
        expected = math.degrees((scipy_rot(a) * scipy_rot(b).inv()).magnitude())
        assert Q.angle_between_deg(a, b) == pytest.approx(expected, abs=1e-6)
    # a pure heading change is all heading, no inclination
    q = RANDOM[0]
    turned = Q.multiply(Q.yaw_rotation(math.radians(30)), q)
    assert Q.heading_error_deg(turned, q) == pytest.approx(30, abs=1e-6)
    assert Q.inclination_error_deg(turned, q) == pytest.approx(0, abs=1e-5)
    tilted = Q.multiply(Q.from_axis_angle((1, 0, 0), math.radians(10)), q)
    assert Q.inclination_error_deg(tilted, q) == pytest.approx(10, abs=1e-6)


@pytest.mark.parametrize("q", RANDOM[:50])
def test_from_accel_levels_the_measured_up(q):
    up_in_sensor = Q.rotate_inverse(q, (0.0, 0.0, 9.81))
    est = Q.from_accel(up_in_sensor)
    assert close(Q.rotate(est, up_in_sensor), (0, 0, 9.81), 1e-9)
    assert Q.yaw_rad(est) == pytest.approx(0.0, abs=1e-9)
    assert Q.inclination_error_deg(est, q) == pytest.approx(0.0, abs=1e-5)


def test_xyzw_reordering_is_the_one_place():
    q = (0.5, 0.1, 0.2, 0.3)
    assert Q.to_xyzw(q) == (0.1, 0.2, 0.3, 0.5)
    assert Q.from_xyzw(Q.to_xyzw(q)) == q


def test_normalize_rejects_zero():
    with pytest.raises(ValueError):
        Q.normalize((0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError):
        Q.from_accel((0.0, 0.0, 0.0))


# --------------------------------------------------------------------------- the numpy kit: the same math in batches

def test_numpy_kit_agrees_with_the_scalar_kit_row_by_row():
    from gateway import quaternion_np as QN
    a, b = np.array(RANDOM[::2]), np.array(RANDOM[1::2])
    v = RNG.normal(size=(len(a), 3))
    products, rotated, back = QN.multiply(a, b), QN.rotate(a, v), QN.rotate_inverse(a, v)
    for i in range(len(a)):
        assert close(products[i], Q.multiply(tuple(a[i]), tuple(b[i])), 1e-12)
        assert close(rotated[i], Q.rotate(tuple(a[i]), tuple(v[i])), 1e-12)
        assert close(back[i], Q.rotate_inverse(tuple(a[i]), tuple(v[i])), 1e-12)
    assert close(QN.conjugate(a), [Q.conjugate(tuple(q)) for q in a], 0)
    yaw = RNG.uniform(-math.pi, math.pi, size=5)
    assert close(QN.yaw_rotation(yaw), [Q.yaw_rotation(y) for y in yaw], 1e-15)
    axis = np.array([0.0, 0.6, 0.8])
    assert close(QN.from_axis_angle(axis, 0.7), Q.from_axis_angle(tuple(axis), 0.7), 1e-15)
    assert close(QN.angle_between_deg(a, b), [Q.angle_between_deg(tuple(x), tuple(y)) for x, y in zip(a, b)], 1e-6)


def test_broad_metric_splits_the_error_into_heading_and_inclination():
    from gateway import quaternion_np as QN
    truth = np.array(RANDOM[:20])
    turned = QN.multiply(QN.yaw_rotation(np.full(20, math.radians(30))), truth)
    err = QN.broad_errors_deg(turned, truth)
    assert np.allclose(err[:, 0], 30, atol=1e-6) and np.allclose(err[:, 1], 30, atol=1e-6)
    assert np.allclose(err[:, 2], 0, atol=1e-5)
    tilted = QN.multiply(QN.from_axis_angle(np.array([1.0, 0.0, 0.0]), np.full(20, math.radians(10))), truth)
    assert np.allclose(QN.broad_errors_deg(2.0 * tilted, truth)[:, 2], 10, atol=1e-6)  # normalized first
    truth[3] = np.nan  # markers not seen: no error, not a wrong one
    err = QN.broad_errors_deg(tilted, truth)
    assert np.isnan(err[3]).all() and not np.isnan(np.delete(err, 3, axis=0)).any()
    # the scalar kit's metric is this one
    assert Q.inclination_error_deg(tuple(tilted[0]), tuple(truth[0])) == pytest.approx(err[0, 2], abs=1e-12)
    assert Q.heading_error_deg(tuple(turned[0]), RANDOM[0]) == pytest.approx(30, abs=1e-6)



def test_the_batch_reorder_matches_the_one_quaternion_reorder():
    from gateway import quaternion_np as QN
    wxyz = np.array(RANDOM[:20])
    xyzw = QN.to_xyzw(wxyz)
    assert np.array_equal(xyzw, [Q.to_xyzw(q) for q in RANDOM[:20]])
    assert np.array_equal(QN.from_xyzw(xyzw), wxyz)
    assert close(xyzw, Rotation.from_quat(xyzw).as_quat(canonical=False))  # scipy reads it as x, y, z, w
