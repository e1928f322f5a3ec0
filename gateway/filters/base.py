"""The interface every orientation filter implements."""

from __future__ import annotations

import abc
import copy
import dataclasses
import math
from typing import Any, ClassVar, Literal

from ..quaternion import IDENTITY, from_accel
from ..sample import Quaternion, Vector3

# What arithmetic on absurd floats raises (math domain error, overflow of `**`, x / 0): a filter's
# update catches these and starts afresh (`_recover`) instead of passing them to the stream.
NUMERIC_ERRORS = (ArithmeticError, ValueError)

# A gap in sensor time longer than this is not integrated (a pause, a replug, a clock jump).
MAX_STEP_S = 0.5
# A filter stays in 9D mode while its last accepted magnetometer reading is at most this old (s):
# mag_uT=None means "no new reading" (sample-and-hold magnetometers), not "no magnetometer".
MAG_HOLD_S = 0.5
# A magnetometer component beyond this is no reading (no magnetometer gives it; Fusion's float32 could
# not even hold it): held readings are finite, not all zero and within it, uT.
_MAG_LIMIT_UT = 1e30

Heading = Literal["settling", "ok", "disturbed", "none"]
HEADING_STATES: tuple[Heading, ...] = ("settling", "ok", "disturbed", "none")


@dataclasses.dataclass(frozen=True, slots=True)
class FilterHealth:
    """What a filter says about itself, in the same few words for every filter (each maps its library's
    own flags onto these; see each filter's `health_state`). On the wire as `health` (`wire()`).

    heading: "ok" (the magnetometer corrects the heading), "settling" (it will, once the filter has
      learned the field it expects: VQF learns it only while the board turns), "disturbed" (the field
      differs from that reference: the heading is held by the gyro), "none" (6D: no recent magnetometer
      reading, or a filter that never uses one).
    accel_rejected: the last accelerometer reading was not used for tilt (linear acceleration); None for
      a filter that never gates it (VQF low-passes instead; the complementary filter with gating off).
    at_rest: the filter's rest detector says the board is still; None for a filter without one.
    warming_up: the filter is still in its start-up phase (its estimate is converging: a comparison
      with another filter means nothing yet).
    """

    heading: Heading
    accel_rejected: bool | None
    at_rest: bool | None
    warming_up: bool
    gyro_only: bool = False  # nothing corrects the estimate (the `gyro` filter)

    @property
    def mode(self) -> str:
        """"9D" while the magnetometer takes part (heading ok or settling), "6D" without it; "gyro"."""
        if self.gyro_only:
            return "gyro"
        return "9D" if self.heading in ("ok", "settling") else "6D"

    def wire(self) -> dict[str, Any]:
        """The sample message's `health` object (`mag_disturbed` kept for older viewers)."""
        return {"mode": self.mode, "heading": self.heading, "accel_rejected": self.accel_rejected,
                "mag_disturbed": self.heading == "disturbed", "at_rest": self.at_rest,
                "warming_up": self.warming_up}


class MagHold:
    """The last usable magnetometer reading and its sensor time: `mag_uT=None` in `update` means "no new
    reading" (the magnetometer is slower than the gyro and holds its value), so a filter goes on using
    the last reading for up to `hold_s`, and counts as 9D that long. The one place that rule lives."""

    __slots__ = ("hold_s", "value", "t_s")

    def __init__(self, hold_s: float = MAG_HOLD_S) -> None:
        self.hold_s = hold_s
        self.value: Vector3 | None = None
        self.t_s: float | None = None

    @staticmethod
    def usable(mag_uT) -> bool:
        """A reading: finite, not all zero (what VQF also skips), and small enough for float32."""
        if mag_uT is None:
            return False
        x, y, z = mag_uT
        lim = _MAG_LIMIT_UT
        return -lim < x < lim and -lim < y < lim and -lim < z < lim and (x != 0.0 or y != 0.0 or z != 0.0)

    def offer(self, t_s: float, mag_uT) -> bool:
        """Keep `mag_uT` as the newest reading if it is usable; True if it was."""
        if not self.usable(mag_uT):
            return False
        self.value, self.t_s = (float(mag_uT[0]), float(mag_uT[1]), float(mag_uT[2])), t_s
        return True

    def recent(self, t_s: float | None) -> bool:
        """A reading at most `hold_s` older than `t_s` (and not from the future: a clock that went back)."""
        return self.t_s is not None and t_s is not None and 0.0 <= t_s - self.t_s <= self.hold_s

    def held(self, t_s: float | None) -> Vector3 | None:
        """The reading to use at `t_s`: the newest one while it is recent, else None (6D)."""
        return self.value if self.recent(t_s) else None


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
        # the local field (norm uT, dip deg) known beforehand (set_mag_reference); None: learned, if at all
        self.mag_reference: tuple[float, float] | None = None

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
        resets, reference = self.resets + 1, self.mag_reference
        self.__init__(self.params)
        self.q, self.resets, self.last_reset = held, resets, reason[:120]
        if reference is not None:
            self.set_mag_reference(*reference)
        return held

    def set_mag_reference(self, norm_uT: float, dip_deg: float) -> bool:
        """The local magnetic field, known beforehand: its norm (uT) and dip (deg below the horizon,
        positive down), from a magnetometer calibration or a simulator that knows its field. A filter
        that checks readings against a reference field starts from this one instead of learning it
        (VQF learns one only while the board turns: at rest it never would). True if the filter uses it."""
        if not (math.isfinite(norm_uT) and norm_uT > 0.0 and math.isfinite(dip_deg) and -90.0 <= dip_deg <= 90.0):
            raise ValueError(f"a magnetic reference needs a norm > 0 and a dip within +-90 deg, "
                             f"got {norm_uT!r} uT, {dip_deg!r} deg")
        self.mag_reference = (float(norm_uT), float(dip_deg))
        return self._use_mag_reference(*self.mag_reference)

    def _use_mag_reference(self, norm_uT: float, dip_deg: float) -> bool:
        """Hands the reference to the library (a filter without one: False, nothing to do)."""
        return False

    def _reset_health(self) -> dict[str, Any]:
        return {"resets": self.resets, "last_reset": self.last_reset}

    @abc.abstractmethod
    def health_state(self) -> FilterHealth:
        """The filter's state in the shared words (`FilterHealth`), from its own flags. Cheap: it goes
        out with every sample."""

    def health(self) -> dict[str, Any]:
        """Internal state a dashboard can show (the health flags, estimates, `resets`). Plain JSON
        types only. Filters add their estimates (gyro bias...)."""
        return {**self.health_flags(), **self._reset_health()}

    def health_flags(self) -> dict[str, Any]:
        """The sample message's `health`: mode, heading, accel_rejected, mag_disturbed, at_rest,
        warming_up (see `FilterHealth`)."""
        return self.health_state().wire()

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "params": dataclasses.asdict(self.params)}

    def copy(self) -> OrientationFilter | None:
        """An independent filter in the same state: fed the same samples, it gives exactly what this
        one would. None while the state cannot be copied (a library's object that hides part of it);
        a replay then keeps the state of a later row. This default is a deep copy (pure-Python
        filters); a filter holding a compiled object copies it through that library's own means."""
        try:
            return copy.deepcopy(self)
        except TypeError:  # an object that cannot be copied
            return None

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

    def start_batches(self, t_s) -> None:
        """Before `run_batch` over a recording a block at a time: whatever the filter would take from
        all of the recording in one `run_batch` (`t_s`, all its times), so the blocks give the very
        floats one call gives. Per-sample filters take nothing (their `run_batch` carries the state)."""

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
