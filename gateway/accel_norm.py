"""Linear acceleration as a fact of the readings, whatever the filter does with them: the
accelerometer's norm more than `THRESHOLD_MPS2` away from its resting norm (about g: the slow
average of the norm, so an accelerometer with an offset of a few 10 mg does not count as pushed).

A filter that gates its tilt correction says so itself (`accel_rejected`); VQF never rejects a
reading (it low-passes them), so without this a push would show nothing under the default filter.
A push of 2-6 m/s^2 changes the norm by its component along gravity (plus h^2 / 2g across it): a
push exactly sideways changes it least.
"""

from __future__ import annotations

import math

from .units import STANDARD_GRAVITY_M_S2

THRESHOLD_MPS2 = 0.5  # ~0.05 g: noise (~3 mg) and a rotating board stay well below it
REFERENCE_TAU_S = 10.0  # how slowly the resting norm follows the readings
MAX_STEP_S = 0.5


class AccelNormWatch:
    """`update(t_s, accel_mps2)` -> True while the norm is off its resting value (a push), False
    otherwise, None without a usable reading."""

    __slots__ = ("reference_mps2", "_last_t_s")

    def __init__(self) -> None:
        self.reference_mps2 = STANDARD_GRAVITY_M_S2
        self._last_t_s: float | None = None

    def update(self, t_s: float, accel_mps2) -> bool | None:
        if accel_mps2 is None:
            return None
        x, y, z = accel_mps2
        norm = math.sqrt(x * x + y * y + z * z)
        if not (math.isfinite(norm) and norm > 0.0 and math.isfinite(t_s)):
            return None
        last, self._last_t_s = self._last_t_s, t_s
        off = abs(norm - self.reference_mps2) > THRESHOLD_MPS2
        step = t_s - last if last is not None else 0.0
        if 0.0 < step <= MAX_STEP_S:
            # a push moves the reference by (its length / tau) of its size: nothing; an offset it learns
            self.reference_mps2 += (norm - self.reference_mps2) * (step / REFERENCE_TAU_S)
        return off
