"""The interface every orientation filter implements."""

from __future__ import annotations

import abc
import dataclasses
from typing import Any, ClassVar

from ..quaternion import IDENTITY, from_accel
from ..sample import Quaternion, Vector3

# A gap in sensor time longer than this is not integrated (a pause, a replug, a clock jump).
MAX_STEP_S = 0.5


class OrientationFilter(abc.ABC):
    """Fuses gyro (rad/s), accelerometer (m/s^2) and optionally magnetometer (uT) samples
    into a sensor-to-ENU quaternion (w, x, y, z).

    `update` takes the sample's sensor time rather than a step, so every filter handles the
    first sample, duplicate time stamps and gaps the same way (see `_step`).
    """

    name: ClassVar[str]
    Params: ClassVar[type]

    def __init__(self, params: Any = None) -> None:
        self.params = params if params is not None else self.Params()
        self.q: Quaternion = IDENTITY
        self._last_t_s: float | None = None

    @abc.abstractmethod
    def update(self, t_s: float, gyro_radps: Vector3, accel_mps2: Vector3,
               mag_uT: Vector3 | None = None) -> Quaternion:
        """Feed one sample; return the orientation estimate after it."""

    def health(self) -> dict[str, Any]:
        """Internal state a dashboard can show (flags, estimates). Plain JSON types only."""
        return {}

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "params": dataclasses.asdict(self.params)}

    def _step(self, t_s: float, accel_mps2: Vector3) -> float | None:
        """The time step to integrate, or None on the first sample / after a gap.

        On the first sample (and after a gap) the orientation starts from the accelerometer's tilt.
        """
        last, self._last_t_s = self._last_t_s, t_s
        if last is None or not (0.0 < t_s - last <= MAX_STEP_S):
            if last is None:
                try:
                    self.q = from_accel(accel_mps2)
                except ValueError:
                    self.q = IDENTITY
            return None
        return t_s - last
