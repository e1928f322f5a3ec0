"""`gyro`: integrates the gyro only, nothing corrects it (the thesis's comparison: it drifts)."""

from __future__ import annotations

from dataclasses import dataclass

from ..quaternion import integrate_body_rate
from ..sample import Quaternion, Vector3
from .base import NUMERIC_ERRORS, FilterHealth, OrientationFilter, error_reason


@dataclass(frozen=True)
class GyroIntegrationParams:
    """No parameters: the start orientation is the first accelerometer reading's tilt."""


class GyroIntegrationFilter(OrientationFilter):
    name = "gyro"
    Params = GyroIntegrationParams

    def update(self, t_s: float, gyro_radps: Vector3, accel_mps2: Vector3,
               mag_uT: Vector3 | None = None) -> Quaternion:
        try:
            dt = self._step(t_s, accel_mps2)
            if dt is not None:
                self.q = integrate_body_rate(self.q, gyro_radps, dt)  # unit, or QuaternionError
        except NUMERIC_ERRORS as exc:
            return self._recover(error_reason(exc))
        return self.q

    def health_state(self) -> FilterHealth:
        """Nothing to report: no magnetometer, no accelerometer, no rest detector; it never converges."""
        return FilterHealth("none", None, None, False, gyro_only=True)
