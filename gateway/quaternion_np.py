"""Quaternion helpers on numpy arrays: the batch twin of `gateway.quaternion` (same conventions).

Quaternions are arrays of shape (..., 4) ordered (w, x, y, z), rotating sensor-frame vectors into
the ENU world frame (v_world = q v_sensor q*); vectors are (..., 3); every function broadcasts.
Used where whole recordings are handled at once: the simulator, the benchmarks, the accuracy tests.
"""

from __future__ import annotations

import numpy as np

_CONJ = np.array([1.0, -1.0, -1.0, -1.0])


def to_xyzw(q) -> np.ndarray:
    """N x 4 (w, x, y, z) -> (x, y, z, w), ROS's and scipy's order: the batch twin of quaternion.to_xyzw."""
    return np.asarray(q)[..., [1, 2, 3, 0]]


def from_xyzw(q_xyzw) -> np.ndarray:
    """N x 4 (x, y, z, w) -> (w, x, y, z): the batch twin of quaternion.from_xyzw."""
    return np.asarray(q_xyzw)[..., [3, 0, 1, 2]]


def multiply(p, q) -> np.ndarray:
    """Hamilton product p (x) q (apply q first, then p)."""
    pw, px, py, pz = np.moveaxis(np.asarray(p, dtype=float), -1, 0)
    qw, qx, qy, qz = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def conjugate(q) -> np.ndarray:
    return np.asarray(q, dtype=float) * _CONJ


def normalize(q) -> np.ndarray:
    """Unit length along the last axis (a zero row gives NaN: no orientation)."""
    q = np.asarray(q, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)


def rotate(q, v) -> np.ndarray:
    """q v q*: a sensor-frame vector expressed in the world frame (R(q) v), for unit q."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def rotate_inverse(q, v) -> np.ndarray:
    """q* v q: a world-frame vector expressed in the sensor frame (R(q)^T v)."""
    return rotate(conjugate(q), v)


def from_axis_angle(axis, angle_rad) -> np.ndarray:
    """Rotation by angle_rad (shape (...)) about a unit axis (shape (..., 3))."""
    half = 0.5 * np.asarray(angle_rad, dtype=float)[..., None]
    return np.concatenate([np.cos(half), np.asarray(axis, dtype=float) * np.sin(half)], axis=-1)


def yaw_rotation(yaw_rad) -> np.ndarray:
    """Rotations about the world Up axis (counter-clockwise seen from above)."""
    half = 0.5 * np.asarray(yaw_rad, dtype=float)
    zero = np.zeros_like(half)
    return np.stack([np.cos(half), zero, zero, np.sin(half)], axis=-1)


def angle_between_deg(a, b) -> np.ndarray:
    """The angle of the rotation that takes a to b, in degrees (0..180), row by row."""
    dot = np.abs(np.sum(normalize(a) * normalize(b), axis=-1))
    return np.degrees(2.0 * np.arccos(np.clip(dot, 0.0, 1.0)))


def broad_errors_deg(estimate, truth) -> np.ndarray:
    """(..., 3): total, heading and inclination error (deg) of estimate against truth: BROAD's metric
    (Laidig et al. 2021) on the world-frame error e = estimate (x) conj(truth), both normalized:
    total = 2 acos(|w|), heading = 2 atan(|z / w|), inclination = 2 acos(sqrt(w^2 + z^2)).
    NaN where the truth is NaN (markers not seen)."""
    e = multiply(normalize(estimate), conjugate(normalize(truth)))
    w, z = np.abs(e[..., 0]), np.abs(e[..., 3])
    total = 2.0 * np.arccos(np.clip(w, 0.0, 1.0))
    heading = 2.0 * np.arctan2(z, w)
    inclination = 2.0 * np.arccos(np.clip(np.sqrt(w * w + z * z), 0.0, 1.0))
    return np.degrees(np.stack([total, heading, inclination], axis=-1))
