"""The interface every orientation filter implements."""

from __future__ import annotations

import abc
import dataclasses
from typing import Any, ClassVar

from ..quaternion import IDENTITY, from_accel
from ..sample import Quaternion, Vector3

# What arithmetic on absurd floats raises (math domain error, overflow of `**`, x / 0): a filter's
# update catches these and starts afresh (`_recover`) instead of passing them to the stream.
NUMERIC_ERRORS = (ArithmeticError, ValueError)

HEALTH_FLAGS = ("mode", "accel_rejected", "mag_disturbed", "at_rest")

# A gap in sensor time longer than this is not integrated (a pause, a replug, a clock jump).
MAX_STEP_S = 0.5
# A filter stays in 9D mode while its last accepted magnetometer reading is at most this old (s):
# mag_uT=None means "no new reading" (sample-and-hold magnetometers), not "no magnetometer".
MAG_HOLD_S = 0.5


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
        self.resets = 0  # times the filter started afresh from a non-finite or exploded state
        self.last_reset: str | None = None  # why it did, the last time

    @abc.abstractmethod
    def update(self, t_s: float, gyro_radps: Vector3, accel_mps2: Vector3,
               mag_uT: Vector3 | None = None) -> Quaternion:
        """Feed one sample; return the orientation estimate after it: always a finite unit quaternion.

        Never raises on any float input: a state that turns non-finite (or arithmetic that fails on an
        absurd value) resets the filter (`_recover`)."""

    def _recover(self, reason: str) -> Quaternion:
        """Starts afresh (as a new filter: the next sample's tilt sets the orientation), counts it in
        `resets`, and returns the last good orientation for the sample that broke the state."""
        held = self.q if is_unit(self.q) else IDENTITY
        resets = self.resets + 1
        self.__init__(self.params)
        self.q, self.resets, self.last_reset = held, resets, reason[:120]
        return held

    def _reset_health(self) -> dict[str, Any]:
        return {"resets": self.resets, "last_reset": self.last_reset}

    def health(self) -> dict[str, Any]:
        """Internal state a dashboard can show (flags, estimates, `resets`). Plain JSON types only."""
        return self._reset_health()

    def health_flags(self) -> dict[str, Any]:
        """The cheap part of `health`, sent with every sample: mode, accel_rejected, mag_disturbed,
        at_rest (whichever the filter has). Filters whose estimates cost something to read override it."""
        h = self.health()
        return {k: h[k] for k in HEALTH_FLAGS if k in h}

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "params": dataclasses.asdict(self.params)}

    def run_batch(self, t_s, gyro_radps, accel_mps2, mag_uT=None):
        """Runs the filter over whole arrays and returns the N x 4 estimates (w, x, y, z), numpy.

        t_s: (N,) s; gyro_radps, accel_mps2: (N, 3); mag_uT: (N, 3) or None (a row with a NaN is
        "no new reading", like `mag_uT=None` in `update`). Continues from the filter's current state
        and leaves it after the last sample. This default calls `update` per sample; filters with
        a compiled core override it (same results up to rounding, much faster).
        """
        import numpy as np
        n = len(t_s)
        out = np.empty((n, 4))
        t_list = np.asarray(t_s, dtype=float).tolist()
        g_list = np.asarray(gyro_radps, dtype=float).tolist()
        a_list = np.asarray(accel_mps2, dtype=float).tolist()
        if mag_uT is None:
            m_list = [None] * n
        else:
            m = np.asarray(mag_uT, dtype=float)
            bad = ~np.isfinite(m).all(axis=1)
            m_list = [None if b else tuple(row) for b, row in zip(bad.tolist(), m.tolist())]
        update = self.update
        for i, (t, g, a, mi) in enumerate(zip(t_list, g_list, a_list, m_list)):
            out[i] = update(t, tuple(g), tuple(a), mi)
        return out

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


def is_unit(q) -> bool:
    """A finite quaternion of unit length (to 1e-6): what every filter must return."""
    w, x, y, z = q
    return 0.999999 < w * w + x * x + y * y + z * z < 1.000001  # False for NaN and inf


def error_reason(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"
