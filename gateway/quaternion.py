"""Quaternion and frame helpers on plain float tuples (fast enough per sample, no numpy); their batch
twin on numpy arrays is `quaternion_np.py` (where BROAD's error metric is defined once).

Convention (the project's, see README): q = (w, x, y, z), unit length, rotating sensor-frame
vectors into the ENU world frame: v_world = q * v_sensor * conj(q).
Libraries that order x, y, z, w (scipy, three.js) are converted with `to_xyzw` / `from_xyzw` only.
"""

from __future__ import annotations

import math

from .sample import Quaternion, Vector3
from .errors import ImuscopeError

IDENTITY: Quaternion = (1.0, 0.0, 0.0, 0.0)


class QuaternionError(ImuscopeError, ValueError):
    """A quaternion that cannot be normalized (zero, or not finite): no orientation. Callers that
    take quaternions from outside (a source, a filter's state) catch it and hold the last one."""


def to_xyzw(q: Quaternion) -> tuple[float, float, float, float]:
    """(w, x, y, z) -> (x, y, z, w), the order of scipy's Rotation and three.js."""
    w, x, y, z = q
    return (x, y, z, w)


def from_xyzw(q_xyzw) -> Quaternion:
    """(x, y, z, w) -> (w, x, y, z)."""
    x, y, z, w = q_xyzw
    return (float(w), float(x), float(y), float(z))


def norm(q: Quaternion) -> float:
    w, x, y, z = q
    return math.sqrt(w * w + x * x + y * y + z * z)


def normalize(q: Quaternion) -> Quaternion:
    """Unit quaternion. The sign is kept (q and -q are the same rotation) so that a stream stays
    continuous. Raises QuaternionError (a ValueError) for a zero or non-finite quaternion.
    """
    n = norm(q)
    if not math.isfinite(n) or n == 0.0:
        raise QuaternionError(f"cannot normalize quaternion {q!r}"[:120])
    w, x, y, z = q
    return (w / n, x / n, y / n, z / n)


def conjugate(q: Quaternion) -> Quaternion:
    w, x, y, z = q
    return (w, -x, -y, -z)


def multiply(a: Quaternion, b: Quaternion) -> Quaternion:
    """Hamilton product a * b (apply b first, then a)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def rotate(q: Quaternion, v: Vector3) -> Vector3:
    """q * v * conj(q) for a unit q: a sensor-frame vector expressed in the world frame."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 * cross(q_vec, v); v' = v + w * t + cross(q_vec, t)
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def rotate_inverse(q: Quaternion, v: Vector3) -> Vector3:
    """conj(q) * v * q: a world-frame vector expressed in the sensor frame."""
    return rotate(conjugate(q), v)


def from_axis_angle(axis: Vector3, angle_rad: float) -> Quaternion:
    ax, ay, az = axis
    n = math.sqrt(ax * ax + ay * ay + az * az)
    if n == 0.0:
        return IDENTITY
    s = math.sin(angle_rad / 2.0) / n
    return (math.cos(angle_rad / 2.0), ax * s, ay * s, az * s)


def from_rotation_vector(rx: float, ry: float, rz: float) -> Quaternion:
    """exp of a rotation vector (axis * angle, rad); exact for any angle."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-12:
        return normalize((1.0, rx / 2.0, ry / 2.0, rz / 2.0))
    s = math.sin(angle / 2.0) / angle
    return (math.cos(angle / 2.0), rx * s, ry * s, rz * s)


def integrate_body_rate(q: Quaternion, gyro_radps: Vector3, dt_s: float) -> Quaternion:
    """Advance q by a body-frame angular rate held for dt: q * exp(omega dt / 2), normalized."""
    gx, gy, gz = gyro_radps
    return normalize(multiply(q, from_rotation_vector(gx * dt_s, gy * dt_s, gz * dt_s)))


def yaw_rotation(yaw_rad: float) -> Quaternion:
    """A rotation about the world Up axis (counter-clockwise seen from above)."""
    return (math.cos(yaw_rad / 2.0), 0.0, 0.0, math.sin(yaw_rad / 2.0))


def to_euler_deg(q: Quaternion) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in degrees: the intrinsic Z-Y'-X'' angles (yaw about Up first).

    Pitch is clamped to [-90, 90]; at +-90 (gimbal lock) roll and yaw share one degree of freedom.
    """
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sin_pitch = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    pitch = math.asin(sin_pitch)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (math.degrees(roll), math.degrees(pitch), math.degrees(yaw))


def from_euler_deg(roll_deg: float, pitch_deg: float, yaw_deg: float) -> Quaternion:
    """Inverse of `to_euler_deg`: yaw(Up) * pitch(y) * roll(x)."""
    qz = yaw_rotation(math.radians(yaw_deg))
    qy = from_axis_angle((0.0, 1.0, 0.0), math.radians(pitch_deg))
    qx = from_axis_angle((1.0, 0.0, 0.0), math.radians(roll_deg))
    return normalize(multiply(multiply(qz, qy), qx))


def yaw_rad(q: Quaternion) -> float:
    """Heading of q: the yaw of its Z-Y'-X'' decomposition, in radians."""
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def angle_between_deg(a: Quaternion, b: Quaternion) -> float:
    """The angle of the rotation that takes a to b, in degrees (0..180)."""
    dot = abs(sum(ai * bi for ai, bi in zip(a, b))) / (norm(a) * norm(b))
    return math.degrees(2.0 * math.acos(min(1.0, dot)))


def inclination_error_deg(estimate: Quaternion, truth: Quaternion) -> float:
    """Tilt part of the world-frame error, heading ignored (BROAD's metric: `quaternion_np.broad_errors_deg`)."""
    return _broad_error_deg(estimate, truth, 2)


def heading_error_deg(estimate: Quaternion, truth: Quaternion) -> float:
    """Heading part of the world-frame error (BROAD's metric: `quaternion_np.broad_errors_deg`)."""
    return _broad_error_deg(estimate, truth, 1)


def _broad_error_deg(estimate: Quaternion, truth: Quaternion, part: int) -> float:
    from .quaternion_np import broad_errors_deg  # numpy: only the tests and benchmarks call these
    return float(broad_errors_deg(normalize(estimate), normalize(truth))[part])


def from_accel(accel: Vector3) -> Quaternion:
    """The level-tilt orientation whose 'up' matches a specific-force reading, with zero heading.

    At rest an accelerometer reads +g along the sensor's up direction; the result rotates
    that direction onto world z. Raises ValueError for a zero vector.
    """
    ax, ay, az = accel
    n = math.sqrt(ax * ax + ay * ay + az * az)
    if n == 0.0 or not math.isfinite(n):
        raise ValueError("accelerometer reads zero: cannot tell up")
    ax, ay, az = ax / n, ay / n, az / n
    # shortest arc from a to z: (1 + a.z, a x z)
    if az < -0.999999:
        tilt = (0.0, 1.0, 0.0, 0.0)  # upside down: half a turn about x
    else:
        tilt = normalize((1.0 + az, ay, -ax, 0.0))
    # remove the heading that the shortest arc may carry, so yaw starts at 0
    return normalize(multiply(yaw_rotation(-yaw_rad(tilt)), tilt))
