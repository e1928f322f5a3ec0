"""`vqf`: the VQF filter of Laidig & Seel (the `vqf` package, C++ core) behind the project's interface.

VQF works in the project's conventions already: quaternions w, x, y, z rotating sensor-frame vectors
into ENU, gyro in rad/s, accelerometer in m/s^2, magnetometer in any unit (uT here). It runs at a
fixed sample time, taken from `rate_hz` or, if that is None, from the median of the first
`STARTUP_STEPS` time steps (the real firmware's first two frames after boot are 3.2 ms apart, then
5 ms: a VQF told the first step would count every later gyro step at 63 %). Without `rate_hz`,
`STARTUP_STEPS` steps in a row that agree with each other and are `RATE_CHANGE` off the filter's
sample time (the board was told SET_ODR) rebuild VQF at their median, its state carried over.
Steps that disagree among themselves (lines stamped by a bursty arrival) change nothing.

Two settings differ from the package defaults:
- `bias_clip_dps` = 5 (VQF's default 2 deg/s silently disables its bias estimation when an axis of the
  gyro is offset by more than that; the L3GD20H's zero-rate level can reach ~2.5 deg/s);
- the estimate is always VQF's 9D quaternion: without (new) magnetometer readings it moves exactly
  like the 6D one, the last magnetic heading correction being kept, so the heading does not jump
  when the magnetometer comes and goes.

`mag_uT=None` means "no new reading": the last reading is fed again for up to `mag_hold_s` (sample
and hold, `MagHold`), so a magnetometer slower than the gyro keeps its full weight.

Health (`health_state`), from VQF's own state as its documentation describes it:
- heading "settling" while VQF has no magnetic field reference yet (`getMagRefNorm()` is 0; the C++
  header documents -1 for it, the code sets 0: both count). VQF accepts its first reference only
  after `magNewFirstTime` (5 s) of a steady field counted while the gyro turns faster than
  `magNewMinGyr` (20 deg/s): a board that rests never gets one. Meanwhile `getMagDistDetected()` is
  true, which is therefore not a disturbance, and VQF corrects the heading with its initial gain
  and then at half its gain (`magRejectionFactor`). "disturbed": a reference exists and
  `getMagDistDetected()` (norm or dip off it by `magNormTh` / `magDipTh`). Rejection off: "ok".
- at_rest: `getRestDetected()` (1.5 s within 2 deg/s and 0.5 m/s^2 of the low-passed readings);
  None when both rest bias estimation and disturbance rejection are off (VQF then does not detect rest).
- accel_rejected: None: VQF never rejects an accelerometer reading, it low-pass filters them (tau_acc_s).
- warming_up: the first `tau_acc_s` of the filter, while VQF's accelerometer low-pass still averages
  its first samples (VQF documents that initialisation; filterVec).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from .. import quaternion_np as qnp
from ..quaternion import IDENTITY, from_accel
from ..sample import Quaternion, Vector3
from .base import MAG_HOLD_S, NUMERIC_ERRORS, FilterHealth, MagHold, OrientationFilter, error_reason, is_unit


@dataclass(frozen=True)
class VQFParams:
    rate_hz: float | None = None
    """Sample rate, Hz. None: 1 / the first time step (VQF runs at a fixed rate)."""
    tau_acc_s: float = 3.0
    """Time constant of the accelerometer (tilt) correction, s (VQF's default)."""
    tau_mag_s: float = 15.0
    """Time constant of the magnetometer (heading) correction, s. VQF's default is 9; on BROAD (one
    set for all trials) 6 -> 2.71, 9 -> 2.43, 12 -> 2.30, 15 -> 2.24, 20 -> 2.24, 30 -> 2.36 deg total."""
    bias_clip_dps: float = 5.0
    """Largest gyro bias VQF may estimate per axis, deg/s (VQF's default is 2; the L3GD20H needs more).
    VQF takes this one in deg/s (its other rates are rad/s): passed through unconverted."""
    motion_bias_estimation: bool = True
    """Estimate the gyro bias during motion too (VQF's default)."""
    rest_bias_estimation: bool = True
    """Estimate the gyro bias at rest (VQF's default)."""
    mag_disturbance_rejection: bool = True
    """Detect magnetic disturbances (field norm / dip off the reference) and stop the heading correction."""
    mag_hold_s: float = MAG_HOLD_S
    """A magnetometer reading is used again for this long when no new one arrives (mag None), s."""
    rest_th_gyro_dps: float = 2.0
    """VQF's rest detection: largest deviation of a gyro reading from its low-passed value, deg/s (VQF's
    default; `restThGyr`, in deg/s as VQF takes it). A device's noise settings set it from its noise."""
    rest_th_accel_mps2: float = 0.5
    """...and of an accelerometer reading, m/s^2 (VQF's default; `restThAcc`)."""
    bias_sigma_rest_dps: float = 0.03
    """How well VQF's bias estimate knows the bias after a rest, deg/s (VQF's default; `biasSigmaRest`).
    A device's noise settings set it from its noise."""


STARTUP_STEPS = 8  # time steps whose median sets the sample time (and that say it changed)
RATE_CHANGE = 0.10  # relative difference that means "the rate changed"
MAX_STEP_S = 0.5  # a longer step is a pause in the stream, not a sample time


class VQFFilter(OrientationFilter):
    name = "vqf"
    Params = VQFParams

    def __init__(self, params: VQFParams | None = None) -> None:
        super().__init__(params)
        self._vqf = None
        self._ts_s: float | None = None
        self._pending: list[tuple] = []  # the first samples, fed once the sample time is known
        self._steps: list[float] = []  # recent time steps (without rate_hz), for the median
        self._mag = MagHold(self.params.mag_hold_s)
        self._mag_np: np.ndarray | None = None  # the held reading as VQF takes it
        self._start_t_s: float | None = None  # sensor time of the first sample (warming up)

    # ------------------------------------------------------------------ the VQF object

    def _make(self, ts_s: float):
        import vqf
        p = self.params
        old = self._vqf
        self._ts_s = ts_s
        self._vqf = vqf.VQF(ts_s, tauAcc=p.tau_acc_s, tauMag=p.tau_mag_s, biasClip=p.bias_clip_dps,
                            motionBiasEstEnabled=p.motion_bias_estimation,
                            restBiasEstEnabled=p.rest_bias_estimation,
                            magDistRejectionEnabled=p.mag_disturbance_rejection,
                            restThGyr=p.rest_th_gyro_dps, restThAcc=p.rest_th_accel_mps2,
                            biasSigmaRest=p.bias_sigma_rest_dps)
        if old is not None:
            self._vqf.state = old.state  # a rate change: orientation, bias and references carry over
        elif self.mag_reference is not None:
            self._use_mag_reference(*self.mag_reference)

    def _use_mag_reference(self, norm_uT: float, dip_deg: float) -> bool:
        """VQF's `setMagRef(norm, dip)` (dip in rad, positive down as VQF computes it): the heading is
        trusted from the first readings that agree with it, no turn needed. Before VQF exists (its
        sample time is not known yet) `_make` hands it over."""
        if self._vqf is not None:
            self._vqf.setMagRef(norm_uT, math.radians(dip_deg))
        return True

    def copy(self) -> VQFFilter:
        """A twin with the whole state: VQF's C++ object through its `state` (VQF's documented
        getter and setter), the rest as a deep copy."""
        core, self._vqf = self._vqf, None
        try:
            twin = copy.deepcopy(self)
        finally:
            self._vqf = core
        if core is not None:
            twin._make(self._ts_s)  # (a fresh object at the same sample time, then the state)
            twin._vqf.state = copy.deepcopy(core.state)
        return twin

    def _note_step(self, step_s: float) -> None:
        """Without `rate_hz`: a rate that changed while streaming rebuilds VQF at the new one."""
        if abs(step_s - self._ts_s) <= RATE_CHANGE * self._ts_s:
            self._steps.clear()
            return
        self._steps.append(step_s)
        if len(self._steps) < STARTUP_STEPS:
            return
        median = float(np.median(self._steps))
        if all(abs(s - median) <= RATE_CHANGE * median for s in self._steps):
            self._make(median)
            self._steps.clear()
        else:
            self._steps.pop(0)

    def _feed(self, gyro: np.ndarray, accel: np.ndarray, mag: np.ndarray | None) -> None:
        if not (np.isfinite(gyro).all() and np.isfinite(accel).all()):
            return
        if mag is None:
            self._vqf.update(gyro, accel)
        else:
            self._vqf.update(gyro, accel, mag)

    def _current(self) -> Quaternion | None:
        """VQF's 9D quaternion, or None when its state is no longer finite (VQF keeps it unit)."""
        q = self._vqf.getQuat9D()
        q = (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
        return q if is_unit(q) else None

    def _held_mag(self, t_s: float, mag_uT) -> np.ndarray | None:
        if self._mag.offer(t_s, mag_uT):
            self._mag_np = np.array(self._mag.value)
        return self._mag_np if self._mag.recent(t_s) else None

    # ------------------------------------------------------------------ interface

    def update(self, t_s: float, gyro_radps: Vector3, accel_mps2: Vector3,
               mag_uT: Vector3 | None = None) -> Quaternion:
        try:
            q = self._update(t_s, gyro_radps, accel_mps2, mag_uT)
        except NUMERIC_ERRORS as exc:
            return self._recover(error_reason(exc))
        if q is None:
            return self._recover("VQF's state is no longer finite")
        self.q = q
        return q

    def _update(self, t_s: float, gyro_radps: Vector3, accel_mps2: Vector3, mag_uT) -> Quaternion | None:
        last = self._last_t_s
        self._last_t_s = t_s
        if self._start_t_s is None:
            self._start_t_s = t_s
        mag = self._held_mag(t_s, mag_uT)
        gyro = np.array(gyro_radps, dtype=float)
        accel = np.array(accel_mps2, dtype=float)
        step_s = t_s - last if last is not None else None
        steady = step_s is not None and 0.0 < step_s <= MAX_STEP_S
        if self._vqf is None:
            if self.params.rate_hz is not None:
                self._make(1.0 / self.params.rate_hz)
            else:
                # the first samples: wait for STARTUP_STEPS time steps; meanwhile, tilt from the accelerometer
                self._pending.append((gyro, accel, mag))
                if steady:
                    self._steps.append(step_s)
                if len(self._steps) < STARTUP_STEPS:
                    self._step_init(accel_mps2)
                    return self.q
                self._make(float(np.median(self._steps)))
                self._steps.clear()
                for pending in self._pending:
                    self._feed(*pending)
                self._pending.clear()
                return self._current()
        elif self.params.rate_hz is None and steady:
            self._note_step(step_s)
        self._feed(gyro, accel, mag)
        return self._current()

    def _step_init(self, accel_mps2: Vector3) -> None:
        try:
            self.q = from_accel(accel_mps2)
        except ValueError:
            self.q = IDENTITY

    def start_batches(self, t_s) -> None:
        """Sets VQF's sample time from a whole recording's times `t_s`: `rate_hz`, or the median time
        step (as one `run_batch` over all of it would), so later `run_batch` calls over blocks of
        the recording give the very floats one call over all of it gives. No-op once VQF runs."""
        if self._vqf is not None:
            return
        if self.params.rate_hz is not None:
            ts = 1.0 / self.params.rate_hz
        else:
            steps = np.diff(np.asarray(t_s, dtype=float))
            steps = steps[(steps > 0) & (steps <= 0.5)]
            ts = float(np.median(steps)) if len(steps) else 0.01
        self._make(ts)

    def run_batch(self, t_s, gyro_radps, accel_mps2, mag_uT=None):
        """VQF's compiled batch update. The sample time is the median time step (or `rate_hz`);
        magnetometer rows with NaN are held from the last reading for `mag_hold_s`, longer gaps run 6D."""
        t = np.asarray(t_s, dtype=float)
        gyr = np.ascontiguousarray(gyro_radps, dtype=float)
        acc = np.ascontiguousarray(accel_mps2, dtype=float)
        n = len(t)
        if n == 0:
            return np.empty((0, 4))
        if self._start_t_s is None:
            self._start_t_s = float(t[0])
        if self._vqf is None:
            self.start_batches(t)
        mag, has_mag = self._batch_mag(t, mag_uT)
        out = np.empty((n, 4))
        # runs of samples with / without a magnetometer reading
        edges = np.flatnonzero(np.diff(has_mag.astype(np.int8))) + 1
        for lo, hi in zip(np.r_[0, edges], np.r_[edges, n]):
            if has_mag[lo]:
                res = self._vqf.updateBatch(gyr[lo:hi], acc[lo:hi], np.ascontiguousarray(mag[lo:hi]))
                out[lo:hi] = res["quat9D"]
            else:
                res = self._vqf.updateBatch(gyr[lo:hi], acc[lo:hi])
                # VQF's 9D quaternion from its 6D one: turned about Up by its heading offset delta
                out[lo:hi] = qnp.multiply(qnp.yaw_rotation(float(self._vqf.getDelta())), res["quat6D"])
        self._last_t_s = float(t[-1])
        bad = ~np.isfinite(out).all(axis=1)
        if bad.any():  # the state broke at some row: from there on, per sample (each update recovers)
            i = int(np.flatnonzero(bad)[0])
            self.q = _unit_row(out[i - 1]) if i > 0 else self.q
            self._recover(f"VQF's state is no longer finite (batch row {i})")
            m = None if mag_uT is None else np.asarray(mag_uT, dtype=float)[i:]
            out[i:] = OrientationFilter.run_batch(self, t[i:], gyr[i:], acc[i:], m)
            return out
        self.q = self._current() or self.q
        return out

    def _batch_mag(self, t: np.ndarray, mag_uT) -> tuple[np.ndarray, np.ndarray]:
        n = len(t)
        hold = self._mag
        if mag_uT is None:
            if hold.value is not None:  # a reading held from before the batch
                has = (t - hold.t_s >= 0) & (t - hold.t_s <= hold.hold_s)
                return np.tile(hold.value, (n, 1)), has
            return np.zeros((n, 3)), np.zeros(n, bool)
        m = np.array(mag_uT, dtype=float)
        valid = np.isfinite(m).all(axis=1) & m.any(axis=1) & (np.abs(m) < 1e30).all(axis=1)
        idx = np.where(valid, np.arange(n), -1)
        np.maximum.accumulate(idx, out=idx)
        held = m[np.maximum(idx, 0)]
        age = np.where(idx >= 0, t - t[np.maximum(idx, 0)], np.inf)
        has = age <= hold.hold_s
        if hold.value is not None:  # before the first reading of the batch: the one held from before
            early = (idx < 0) & (t - hold.t_s <= hold.hold_s)
            held[early] = hold.value
            has |= early
        if valid.any():
            last = int(np.flatnonzero(valid)[-1])
            hold.offer(float(t[last]), tuple(m[last].tolist()))
            self._mag_np = np.array(hold.value)
        return held, has

    def health_state(self) -> FilterHealth:
        p = self.params
        detects_rest = p.rest_bias_estimation or p.mag_disturbance_rejection
        warming = (self._start_t_s is None or self._last_t_s is None
                   or self._last_t_s - self._start_t_s < p.tau_acc_s)
        v = self._vqf
        if v is None:
            return FilterHealth("none", None, False if detects_rest else None, True)
        if not self._mag.recent(self._last_t_s):
            heading = "none"
        elif not p.mag_disturbance_rejection:
            heading = "ok"
        elif v.getMagRefNorm() <= 0.0:
            heading = "settling"
        else:
            heading = "disturbed" if v.getMagDistDetected() else "ok"
        return FilterHealth(heading, None, bool(v.getRestDetected()) if detects_rest else None, warming)

    def health(self) -> dict:
        bias = [0.0, 0.0, 0.0] if self._vqf is None else [float(b) for b in self._vqf.getBiasEstimate()[0]]
        if not all(math.isfinite(b) for b in bias):  # (the next update sees the state and recovers)
            bias = [0.0, 0.0, 0.0]
        return {**self.health_flags(), "gyro_bias_radps": bias, **self._reset_health()}


def _unit_row(q: np.ndarray) -> Quaternion:
    w, x, y, z = (float(v) for v in q)
    return (w, x, y, z) if is_unit((w, x, y, z)) else IDENTITY
