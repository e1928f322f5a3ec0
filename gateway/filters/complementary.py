"""`complementary`: the thesis's quaternion complementary filter (after Philip Schmidt), made right.

Each update, in named steps:
1. `_estimate_bias`: while the rest detector says the sensor is still, the gyro bias follows the
   mean gyro reading (the zero-rate offset of the L3GD20H is a few deg/s and would otherwise tilt
   the estimate by bias / gain).
2. `_tilt_correction`: the accelerometer, rotated into the world frame with the current estimate,
   should point straight up; the cross product with world up is the tilt error (its length is the
   sine of the error angle). Rotated back into the sensor frame and scaled by the gain, it is added
   to the bias-corrected gyro rate. The tilt error therefore decays with time constant 1 / gain,
   independent of the sample rate (the thesis used an implicit gain of 1 /s).
3. `integrate_body_rate`: q <- q * exp(omega dt / 2), normalized.

Without a magnetometer heading is only held by the gyro (it drifts slowly, as in the thesis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..quaternion import integrate_body_rate, rotate, rotate_inverse
from ..rest_detector import RestDetector, RestParams
from ..sample import Quaternion, Vector3
from .base import OrientationFilter


@dataclass(frozen=True)
class ComplementaryParams:
    gain_per_s: float = 0.1
    """Accelerometer correction gain, 1/s: tilt errors decay with time constant 1/gain.
    Higher follows gravity faster but lets linear acceleration tilt the estimate.
    0.1 measured best on BROAD's real recordings, 0.2 on the simulator (README, `make bench`)."""
    startup_gain_per_s: float = 5.0
    """Gain for the first `startup_s` seconds, so a wrong start converges in about a second."""
    startup_s: float = 1.0
    """Length of the start-up phase, s."""
    estimate_bias: bool = True
    """Estimate the gyro zero-rate offset whenever the rest detector says the sensor is still."""
    bias_time_constant_s: float = 0.5
    """How fast the bias estimate follows the mean gyro reading at rest, s."""
    rest: RestParams = field(default_factory=RestParams)
    """Rest detection thresholds (see gateway/rest_detector.py)."""


class ComplementaryFilter(OrientationFilter):
    name = "complementary"
    Params = ComplementaryParams

    def __init__(self, params: ComplementaryParams | None = None) -> None:
        super().__init__(params)
        self.bias_radps: Vector3 = (0.0, 0.0, 0.0)
        self.rest = RestDetector(self.params.rest)
        self.elapsed_s = 0.0
        self.tilt_error_deg = 0.0

    def update(self, t_s: float, gyro_radps: Vector3, accel_mps2: Vector3,
               mag_uT: Vector3 | None = None) -> Quaternion:
        dt = self._step(t_s, accel_mps2)
        if dt is None:
            return self.q
        self.elapsed_s += dt
        if self.params.estimate_bias:
            self._estimate_bias(dt, gyro_radps, accel_mps2)
        bx, by, bz = self.bias_radps
        rate = (gyro_radps[0] - bx, gyro_radps[1] - by, gyro_radps[2] - bz)
        cx, cy, cz = self._tilt_correction(accel_mps2)
        self.q = integrate_body_rate(self.q, (rate[0] + cx, rate[1] + cy, rate[2] + cz), dt)
        return self.q

    def _gain(self) -> float:
        p = self.params
        return p.startup_gain_per_s if self.elapsed_s < p.startup_s else p.gain_per_s

    def _estimate_bias(self, dt: float, gyro_radps: Vector3, accel_mps2: Vector3) -> None:
        if not self.rest.update(dt, gyro_radps, accel_mps2):
            return
        alpha = min(1.0, dt / self.params.bias_time_constant_s)
        lp = self.rest.gyro_mean_radps
        b = self.bias_radps
        self.bias_radps = (b[0] + alpha * (lp[0] - b[0]),
                           b[1] + alpha * (lp[1] - b[1]),
                           b[2] + alpha * (lp[2] - b[2]))

    def _tilt_correction(self, accel_mps2: Vector3) -> Vector3:
        ax, ay, az = rotate(self.q, accel_mps2)
        n = math.sqrt(ax * ax + ay * ay + az * az)
        if n == 0.0:
            return (0.0, 0.0, 0.0)
        # error = (a_world / |a|) x up, up = (0, 0, 1)
        ex, ey = ay / n, -ax / n
        self.tilt_error_deg = math.degrees(math.asin(min(1.0, math.hypot(ex, ey))))
        k = self._gain()
        cx, cy, cz = rotate_inverse(self.q, (ex, ey, 0.0))
        return (k * cx, k * cy, k * cz)

    def health(self) -> dict:
        return {
            "at_rest": self.rest.at_rest,
            "gyro_bias_radps": list(self.bias_radps),
            "tilt_error_deg": self.tilt_error_deg,
        }
