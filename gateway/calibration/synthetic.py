"""Synthetic calibration sessions from the simulator's sensor model (tests, demos, benchmarks).

The simulator's scenarios cannot hold six faces or sweep every orientation, so this builds
orientation paths for those procedures and measures them with the same model as
gateway/sources/simulator.py (`Simulator` supplies the seeded device constants: accelerometer offset, gyro
offset, hard iron h and soft iron S with m = S m_true + h, and the Earth field; its `SensorModel`
supplies noise and LSB sizes). An optional accelerometer scale error (the simulator has none) lets
tests check the scale fit: reading = scale * true + offset.
"""

from __future__ import annotations

import math

import numpy as np

from .. import quaternion_np as qnp
from ..sample import ImuSample
from ..sources.simulator import Simulator, _quantize
from ..units import STANDARD_GRAVITY_M_S2

_FACE_QUATS = {  # w, x, y, z: body orientation with that axis up
    "+z": (1.0, 0.0, 0.0, 0.0),
    "-z": (0.0, 1.0, 0.0, 0.0),
    "+x": (math.cos(-math.pi / 4), 0.0, math.sin(-math.pi / 4), 0.0),
    "-x": (math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0),
    "+y": (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0),
    "-y": (math.cos(-math.pi / 4), math.sin(-math.pi / 4), 0.0, 0.0),
}


def random_quaternions(n: int, rng: np.random.Generator) -> np.ndarray:
    q = rng.standard_normal((n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _slerp(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    if np.dot(q0, q1) < 0:
        q1 = -q1
    dot = min(1.0, float(np.dot(q0, q1)))
    theta = math.acos(dot)
    if theta < 1e-9:
        return np.tile(q0, (len(s), 1))
    return (np.sin((1 - s) * theta)[:, None] * q0 + np.sin(s * theta)[:, None] * q1) / math.sin(theta)


def path(targets: list[np.ndarray], rate_hz: float, hold_s: float, move_s: float) -> np.ndarray:
    """Orientation per sample: hold each target for hold_s, minimum-jerk moves of move_s between."""
    out = []
    n_hold, n_move = max(1, int(round(hold_s * rate_hz))), max(2, int(round(move_s * rate_hz)))
    tau = np.arange(n_move) / n_move
    s = tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)
    for i, q in enumerate(targets):
        if i:
            out.append(_slerp(targets[i - 1], q, s))
        if n_hold:
            out.append(np.tile(q, (n_hold, 1)))
    return np.vstack(out)


def six_position_targets(rng: np.random.Generator, tilt_deg: float = 3.0,
                         faces=("+z", "-z", "+x", "-x", "+y", "-y")) -> list[np.ndarray]:
    out = []
    for f in faces:
        yaw = qnp.yaw_rotation(rng.uniform(0, 2 * math.pi))
        tilt_axis = np.array([*rng.standard_normal(2), 0.0])
        tilt = qnp.from_axis_angle(tilt_axis / np.linalg.norm(tilt_axis), math.radians(rng.uniform(0, tilt_deg)))
        out.append(qnp.multiply(qnp.multiply(tilt, yaw), np.array(_FACE_QUATS[f])))
    return out


def sweep_targets(rng: np.random.Generator, n: int = 40) -> list[np.ndarray]:
    return list(random_quaternions(n, rng))


def measure(sim: Simulator, quats: np.ndarray, rate_hz: float, rng: np.random.Generator,
            accel_scale=(1.0, 1.0, 1.0), t0_s: float = 0.0) -> list[ImuSample]:
    """ImuSamples for an orientation path (N, 4), rate_hz, measured with sim's model."""
    s = sim.sensors
    n = len(quats)
    # body rate from consecutive orientations: q_k* (x) q_k+1 = exp(w dt / 2)
    rel = qnp.multiply(qnp.conjugate(quats[:-1]), quats[1:])
    rel *= np.where(rel[:, :1] < 0, -1.0, 1.0)
    omega = np.zeros((n, 3))
    sin_half = np.linalg.norm(rel[:, 1:], axis=1)
    angle = 2 * np.arctan2(sin_half, rel[:, 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        axis = np.where(sin_half[:, None] > 1e-12, rel[:, 1:] / sin_half[:, None], 0.0)
    omega[1:] = axis * (angle * rate_hz)[:, None]
    noise = rng.standard_normal((n, 9))
    f = qnp.rotate_inverse(quats, np.array([0.0, 0.0, STANDARD_GRAVITY_M_S2]))
    accel = f * np.asarray(accel_scale) + sim.accel_offset_mps2 + noise[:, :3] * s.accel_noise_mps2
    accel = _quantize(accel, s.accel_lsb_mps2, s.accel_range_mps2)
    gyro = omega + sim.gyro_offset_radps + noise[:, 3:6] * s.gyro_noise_rms_radps(rate_hz)
    gyro = _quantize(gyro, s.gyro_lsb_radps, s.gyro_range_radps)
    mag = qnp.rotate_inverse(quats, sim.mag_field_world_uT) @ sim.mag_soft_iron.T + sim.mag_hard_iron_uT
    mag = mag + noise[:, 6:9] * s.mag_noise_uT
    mag = _quantize(mag, np.array([s.mag_lsb_xy_uT, s.mag_lsb_xy_uT, s.mag_lsb_z_uT]), s.mag_range_uT)
    t = t0_s + np.arange(n) / rate_hz
    return [ImuSample(t_s=float(ti), accel_mps2=tuple(a), gyro_radps=tuple(g), mag_uT=tuple(m))
            for ti, a, g, m in zip(t.tolist(), accel.tolist(), gyro.tolist(), mag.tolist())]


def calibration_session(seed: int = 1, rate_hz: float = 100.0, accel_scale=(1.0, 1.0, 1.0),
                        steps=("gyro", "accel", "mag"), sweep_targets_n: int = 40,
                        tilt_deg: float = 3.0) -> tuple[Simulator, list[ImuSample]]:
    """A whole session: 3 s still (gyro), six faces held 3 s each, then a sweep through
    `sweep_targets_n` random orientations (1.5 s per move). Returns (the simulator holding the
    true constants, the samples)."""
    sim = Simulator("rest", rate_hz=rate_hz, seed=seed, mag_calibrated=False)
    rng = np.random.default_rng(seed + 1000)
    targets = [sim.start_quat]
    if "accel" in steps:
        targets += six_position_targets(rng, tilt_deg)
    q = path(targets, rate_hz, hold_s=3.0, move_s=1.5)
    parts = [q]
    if "mag" in steps:
        sweep = [targets[-1]] + sweep_targets(rng, sweep_targets_n)
        parts.append(path(sweep, rate_hz, hold_s=0.0, move_s=1.5)[1:])
    return sim, measure(sim, np.vstack(parts), rate_hz, rng, accel_scale)
