"""The dip (inclination) of the local magnetic field, from the magnetometer sweep: the angle of the
corrected field below the horizon, the horizon being the plane normal to the accelerometer's reading
while the board turns slowly. With the field's norm it is the reference a filter can start from
(VQF `setMagRef(norm, dip)`), so a board at rest gets a trusted heading without turning first.

At rest the accelerometer reads +g along Up (sensor frame), so for the unit field m and the unit
reading a: a . m = -sin(dip) (dip positive below the horizon, as VQF and the complementary filter
count it). The median over the kept pairs makes a few pushed readings harmless.
"""

from __future__ import annotations

import math

import numpy as np

MAX_PAIRS = 1200  # kept readings (the oldest half thinned when full)
MAX_RATE_RADPS = math.radians(90.0)  # faster turns add centripetal acceleration: not kept
GRAVITY_BAND_MPS2 = (8.8, 10.8)  # a reading this far from g is a push, not the horizon
MIN_PAIRS = 20


class DipSamples:
    def __init__(self) -> None:
        self._accel: list[tuple[float, float, float]] = []
        self._mag: list[tuple[float, float, float]] = []

    def add(self, sample) -> None:
        a, m, g = sample.accel_mps2, sample.mag_uT, sample.gyro_radps
        if a is None or m is None:
            return
        if g is not None and math.sqrt(g[0] ** 2 + g[1] ** 2 + g[2] ** 2) > MAX_RATE_RADPS:
            return
        norm = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
        if not GRAVITY_BAND_MPS2[0] <= norm <= GRAVITY_BAND_MPS2[1]:
            return
        self._accel.append(tuple(a))
        self._mag.append(tuple(m))
        if len(self._accel) >= MAX_PAIRS:
            del self._accel[:MAX_PAIRS // 2:2], self._mag[:MAX_PAIRS // 2:2]

    def dip_deg(self, fit) -> float | None:
        """The median dip through the fitted model (`fit.correct`), deg; None with too few readings."""
        if len(self._accel) < MIN_PAIRS:
            return None
        a = np.asarray(self._accel)
        m = fit.correct(np.asarray(self._mag))
        a /= np.linalg.norm(a, axis=1, keepdims=True)
        mn = np.linalg.norm(m, axis=1, keepdims=True)
        ok = mn[:, 0] > 0
        if ok.sum() < MIN_PAIRS:
            return None
        s = -np.sum(a[ok] * (m[ok] / mn[ok]), axis=1)
        dip = float(np.degrees(np.arcsin(np.clip(np.median(s), -1.0, 1.0))))
        return round(dip, 2)
