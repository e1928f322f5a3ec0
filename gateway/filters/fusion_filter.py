"""`fusion`: x-io Technologies' Fusion AHRS (revised Madgwick; the `imufusion` package, C core).

Fusion's own conventions differ from the project's in two places, both converted here only:
- units: Fusion wants the gyro in deg/s and the accelerometer in g (`_to_fusion`); the magnetometer
  in any unit (uT here);
- earth frame: Fusion defaults to NWU; this wrapper sets its ENU convention, so its quaternion
  (w, x, y, z, sensor -> earth) is the project's as it is. NB: `imufusion.AhrsSettings(...)`
  ignores keyword arguments in 1.3.3; the settings are assigned as attributes (`_settings`).

Gyro bias: Fusion's `Bias` module (it learns the offset while the gyro is still), as the library
intends. `mag_uT=None` means "no new reading": the last reading is used again for up to `mag_hold_s`
(`MagHold`).

Health (`health_state`), from Fusion's flags and internal states as its README documents them
(imufusion 1.3.3 names: `startup` is the README's `initialising`, `overrange_recovery` its
`angularRateRecovery`, `rejection_timeout` its `recoveryTriggerPeriod`):
- warming_up: `flags.startup`: the 3 s initialisation (gain ramped down from 10, rejection off),
  at the start and again after an angular rate recovery;
- heading "settling" while initialising with a magnetometer; "disturbed" while
  `internal_states.magnetometer_ignored` (the reading's heading is more than `mag_rejection_deg`
  off the estimate; during a magnetic recovery it is used again and this is false); "none" without
  a recent reading;
- accel_rejected: `internal_states.accelerometer_ignored` (more than `accel_rejection_deg` off the
  estimated gravity); None when rejection is off (`accel_rejection_deg` 0 or `gain` 0);
- at_rest: None: Fusion's AHRS has no rest detector (its `Bias` module keeps its stationary timer to
  itself).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from ..quaternion import normalize
from ..sample import Quaternion, Vector3
from ..units import DEG_PER_RAD, STANDARD_GRAVITY_M_S2
from .base import MAG_HOLD_S, NUMERIC_ERRORS, FilterHealth, MagHold, OrientationFilter, error_reason, is_unit

_FLOAT32_SAFE = 1e30  # Fusion computes in float32 (max ~3.4e38): larger inputs cannot even be cast


def _castable(v: Vector3) -> bool:
    """Finite and small enough for Fusion's float32 (in any of the units it gets)."""
    x, y, z = v
    return -_FLOAT32_SAFE < x < _FLOAT32_SAFE and -_FLOAT32_SAFE < y < _FLOAT32_SAFE and -_FLOAT32_SAFE < z < _FLOAT32_SAFE


def _to_fusion(gyro_radps, accel_mps2) -> tuple[np.ndarray, np.ndarray]:
    """Project units -> Fusion's: rad/s -> deg/s, m/s^2 -> g."""
    return np.asarray(gyro_radps, dtype=float) * DEG_PER_RAD, np.asarray(accel_mps2, dtype=float) / STANDARD_GRAVITY_M_S2


@dataclass(frozen=True)
class FusionParams:
    gain: float = 0.5
    """Fusion's gain (dimensionless, its default 0.5): how strongly accelerometer and magnetometer
    correct the gyro. Fusion starts with a high gain that ramps down over its 3 s start-up."""
    gyro_range_dps: float = 0.0
    """Gyro full scale, deg/s: readings near it make Fusion re-initialise (saturation recovery).
    0 disables it (the default: a false reset costs more than a missed one; 245 is the L3GD20H's
    scale as the firmware sets it, BROAD's IMU goes to 2000)."""
    accel_rejection_deg: float = 10.0
    """Accelerometer readings more than this many degrees off the estimated gravity are ignored, deg
    (0 disables rejection)."""
    mag_rejection_deg: float = 10.0
    """Magnetometer readings more than this many degrees off the estimated heading are ignored, deg
    (0 disables rejection)."""
    rejection_timeout_s: float = 5.0
    """After this long of continuous rejection Fusion re-initialises from the sensors, s."""
    estimate_bias: bool = True
    """Run Fusion's gyro bias module (learns the offset while the gyro is still)."""
    bias_threshold_dps: float = 3.0
    """The bias module treats the gyro as still while every axis reads below this, deg/s (its default)."""
    bias_period_s: float = 3.0
    """...for at least this long, s (its default)."""
    rate_hz: float | None = None
    """Nominal sample rate, Hz: only sets Fusion's timeouts and the bias module's timing (every
    update integrates the measured time step). None: 1 / the first time step."""
    mag_hold_s: float = MAG_HOLD_S
    """A magnetometer reading is used again for this long when no new one arrives (mag None), s."""


class FusionFilter(OrientationFilter):
    name = "fusion"
    Params = FusionParams

    def __init__(self, params: FusionParams | None = None) -> None:
        super().__init__(params)
        import imufusion
        self._imufusion = imufusion
        p = self.params
        self._ahrs = None
        self._bias = None
        self._rate_hz: float | None = None  # what _make set Fusion's timing from
        self._fed = False  # an update reached Fusion's objects
        self._still_rows: int | None = 0  # the bias module's stationary timer: rows still (None: unknown)
        if p.rate_hz is not None:
            self._make(p.rate_hz)
        self._mag = MagHold(p.mag_hold_s)
        self._mag_np: np.ndarray | None = None  # the held reading as Fusion takes it
        self._period_s: float | None = None

    def _make(self, rate_hz: float) -> None:
        imufusion, p = self._imufusion, self.params
        self._rate_hz = rate_hz
        self._ahrs = imufusion.Ahrs()
        self._ahrs.set_settings(self._settings(rate_hz))
        if p.estimate_bias:
            bs = imufusion.BiasSettings()
            bs.sample_rate = rate_hz
            bs.stationary_threshold = p.bias_threshold_dps
            bs.stationary_period = p.bias_period_s
            self._bias = imufusion.Bias()
            self._bias.set_settings(bs)

    def _settings(self, rate_hz: float):
        p = self.params
        s = self._imufusion.AhrsSettings()
        s.convention = self._imufusion.CONVENTION_ENU
        s.gain = p.gain
        s.gyroscope_range = p.gyro_range_dps
        s.acceleration_rejection = p.accel_rejection_deg
        s.magnetic_rejection = p.mag_rejection_deg
        s.rejection_timeout = p.rejection_timeout_s
        s.sample_rate = rate_hz
        return s

    def update(self, t_s: float, gyro_radps: Vector3, accel_mps2: Vector3,
               mag_uT: Vector3 | None = None) -> Quaternion:
        try:
            q = self._update(t_s, gyro_radps, accel_mps2, mag_uT)
        except NUMERIC_ERRORS as exc:
            return self._recover(error_reason(exc))
        if not is_unit(q):
            return self._recover("Fusion's state is no longer finite")
        self.q = q
        return q

    def _update(self, t_s: float, gyro_radps: Vector3, accel_mps2: Vector3, mag_uT) -> Quaternion:
        if self._mag.offer(t_s, mag_uT):
            self._mag_np = np.array(self._mag.value)
        dt = self._step(t_s, accel_mps2)
        if dt is None:
            return self.q
        if not (_castable(gyro_radps) and _castable(accel_mps2)):
            return self.q  # no reading (a NaN, or beyond float32): held, as VQF does
        gyro, accel = _to_fusion(gyro_radps, accel_mps2)
        if self._ahrs is None:
            self._make(1.0 / dt)
        if self._bias is not None:
            gyro = self._bias.update(gyro)
            self._count_still(float(np.max(np.abs(gyro))))
        self._fed = True
        if dt != self._period_s:
            self._ahrs.set_sample_period(dt)
            self._period_s = dt
        if self._mag.recent(self._last_t_s):
            self._ahrs.update(gyro, accel, self._mag_np)
        else:
            self._ahrs.update_no_magnetometer(gyro, accel)
        q = self._ahrs.get_quaternion()  # float32: normalized again in double (QuaternionError if not finite)
        return normalize((float(q[0]), float(q[1]), float(q[2]), float(q[3])))

    def _count_still(self, peak_dps: float) -> None:
        """Follows the bias module's stationary timer: zeroed by a row whose gyro less the offset is
        above the threshold on an axis, else counted up to its timeout. A row too near the threshold
        to tell what Fusion's float32 comparison saw makes it unknown until the next moving row."""
        threshold = self.params.bias_threshold_dps
        if peak_dps > threshold * (1 + 1e-5):
            self._still_rows = 0
        elif peak_dps < threshold * (1 - 1e-5) and self._still_rows is not None:
            self._still_rows = min(self._still_rows + 1, self._bias_timeout_rows() + 2)
        else:
            self._still_rows = None

    def _bias_timeout_rows(self) -> int:
        """The bias module's timeout in rows (its period times the sample rate, in float32 as Fusion)."""
        return int(np.float32(self.params.bias_period_s) * np.float32(self._rate_hz))

    def copy(self) -> FusionFilter | None:
        """A twin, re-created: Fusion's C objects cannot be copied, and part of their state is hidden
        from Python. A new pair is in the same state when the hidden part is known, which holds
        after a row where the start-up ramp is over (`skip_startup` gives its end), no overrange
        recovery runs, neither rejection's recovery trigger counts (at 0 its threshold is back at
        the timeout, as after a restart), and the bias module's stationary timer is known (zeroed by
        a moving row, then counted up to its timeout: a fresh module is brought to the same count by
        as many still rows, and its offset then set). The orientation (`set_quaternion`) and the
        bias offset (`set_offset`) carry over exactly, float32 both ways; the rest is Python's.
        Otherwise None: a replay keeps the state of a later row."""
        if self._ahrs is not None and self._fed:
            flags, states = self._ahrs.get_flags(), self._ahrs.get_internal_states()
            if (flags.startup or flags.overrange_recovery or states.acceleration_recovery_trigger
                    or states.magnetic_recovery_trigger or (self._bias is not None and self._still_rows is None)):
                return None
        twin = copy.copy(self)
        twin._mag = copy.copy(self._mag)
        twin._mag_np = None if self._mag_np is None else self._mag_np.copy()
        twin._ahrs = twin._bias = None
        if self._rate_hz is not None:
            twin._make(self._rate_hz)
        if self._fed:
            twin._ahrs.skip_startup()
            twin._ahrs.set_quaternion(self._ahrs.get_quaternion())
            if self._period_s is not None:
                twin._ahrs.set_sample_period(self._period_s)
            if self._bias is not None:
                still = np.zeros(3)
                for _ in range(self._still_rows):  # the timer where it is: as many still rows, then the offset
                    twin._bias.update(still)
                twin._bias.set_offset(self._bias.get_offset())
        return twin

    def health_state(self) -> FilterHealth:
        p = self.params
        rejects_accel = p.accel_rejection_deg > 0.0 and p.gain > 0.0
        recent = self._mag.recent(self._last_t_s)
        if self._ahrs is None:
            return FilterHealth("settling" if recent else "none", False if rejects_accel else None, None, True)
        states = self._ahrs.get_internal_states()
        initialising = bool(self._ahrs.get_flags().startup)
        if not recent:
            heading = "none"
        elif initialising:
            heading = "settling"
        else:
            heading = "disturbed" if states.magnetometer_ignored else "ok"
        accel = bool(states.accelerometer_ignored) if rejects_accel else None
        return FilterHealth(heading, accel, None, initialising)

    def health(self) -> dict:
        bias = self._bias.get_offset() / DEG_PER_RAD if self._bias is not None else np.zeros(3)
        if not np.isfinite(bias).all():  # (the next update sees the state and recovers)
            bias = np.zeros(3)
        return {**self.health_flags(), "gyro_bias_radps": [float(b) for b in bias], **self._reset_health()}
