"""`complementary`: the thesis's quaternion complementary filter (after Philip Schmidt), made right.

Each update, in named steps:
1. `_estimate_bias`: while the rest detector says the sensor is still, the gyro bias follows the
   mean gyro reading (the zero-rate offset of the L3GD20H is a few deg/s and would otherwise tilt
   the estimate by bias / gain). In motion a small integral term (`bias_gain_per_s2`) keeps
   learning the bias from the accelerometer's tilt error, as in Mahony's filter.
2. `_tilt_correction`: the accelerometer, rotated into the world frame with the current estimate,
   should point straight up; the cross product with world up is the tilt error (its length is the
   sine of the error angle). Rotated back into the sensor frame and scaled by the gain, it is added
   to the bias-corrected gyro rate. The tilt error therefore decays with time constant 1 / gain,
   independent of the sample rate (the thesis used an implicit gain of 1 /s).
   Gating: a reading whose norm is far from g, or which disagrees with the estimate by more than
   `accel_reject_deg`, is linear acceleration, not gravity, and is not used (`accel_rejected`);
   after `rejection_timeout_s` of continuous rejection it is used again (so the filter recovers
   from a wrong estimate).
3. `integrate_body_rate`: q <- q * exp(omega dt / 2), normalized.
4. `_mag_correction` (9D, the part the thesis left unfinished): the magnetometer reading, rotated
   into the world frame with the current (tilt-corrected) estimate, is projected onto the horizontal
   plane: that is the tilt-compensated field. Its angle from magnetic north is the heading error,
   which is removed by a rotation about world Up only (so the magnetometer can never tilt the
   estimate), with time constant 1 / `mag_gain_per_s`. The first reading sets the heading directly.
   Gating: the field's norm and dip angle are compared with a slowly learned reference; a reading
   off by more than `mag_norm_tolerance` / `mag_dip_tolerance_deg` is a magnetic disturbance
   (`mag_disturbed`) and is not used. A disturbance lasting `mag_new_field_s` is taken as the new
   normal (the board was carried elsewhere).

Health (`health_state`): heading "ok" while an accepted magnetometer reading is at most `mag_hold_s` old
(`MagHold`: `mag_uT=None` means "no new reading", so the sample-and-hold magnetometer of the board and
of the simulator does not switch the filter to 6D between its readings), "disturbed" while recent
readings are gated as a disturbance, else "none" (6D: heading held by the gyro). The first reading is
the reference, so there is no "settling". accel_rejected: the gating above (None with gating off, the
default: `accel_norm_tolerance_mps2` 1e9 and `accel_reject_deg` 180). at_rest: the rest detector
(None without bias estimation, which runs it). warming_up: the start-up phase (`startup_s`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..quaternion import integrate_body_rate, multiply, normalize, rotate, rotate_inverse, yaw_rotation
from .rest_detector import RestDetector, RestParams
from ..sample import Quaternion, Vector3
from ..units import STANDARD_GRAVITY_M_S2
from .base import NUMERIC_ERRORS, FilterHealth, MagHold, OrientationFilter, error_reason


@dataclass(frozen=True)
class ComplementaryParams:
    gain_per_s: float = 0.5
    """Accelerometer correction gain, 1/s: tilt errors decay with time constant 1/gain (with
    `accel_lowpass_s` = 0; with the low-pass the decay is a damped second-order response).
    Higher follows gravity faster but lets linear acceleration tilt the estimate. BROAD 6D
    inclination (mean per-trial RMSE): without the low-pass 1.96 deg at 0.1 (the best gain then),
    with a 3 s low-pass 0.96 at 0.1, 0.75 at 0.2, 0.68 at 0.3, 0.64 at 0.5."""
    startup_gain_per_s: float = 5.0
    """Accelerometer and magnetometer gain for the first `startup_s` seconds, 1/s, so a wrong start
    converges in about a second."""
    startup_s: float = 1.0
    """Length of the start-up phase, s."""
    estimate_bias: bool = True
    """Estimate the gyro zero-rate offset (at rest from the mean reading, in motion from the tilt error)."""
    bias_time_constant_s: float = 0.5
    """How fast the bias estimate follows the mean gyro reading at rest, s."""
    bias_gain_per_s2: float = 0.0
    """Integral gain of the in-motion bias estimate, 1/s^2 (rad/s of bias per rad of tilt error
    per second); 0 disables it (only the rest estimate is used)."""
    bias_clip_radps: float = math.radians(5.0)
    """The bias estimate is limited to +- this per axis, rad/s (L3GD20H zero-rate level: a few deg/s)."""
    rest_gain_per_s: float = 0.5
    """Accelerometer gain while the rest detector says the sensor is still, 1/s (at rest the reading
    is gravity alone, so a higher gain may remove the tilt error collected in motion quickly).
    Without the low-pass BROAD 6D gave 1.96 deg at 0.1 (no boost), 1.87 at 2; with it, the rest
    boost no longer helps (0.664 at 2.0 vs 0.644 at 0.5, with gain 0.5)."""
    accel_lowpass_s: float = 3.0
    """Time constant of a low-pass on the accelerometer reading in the (estimated) world frame, s
    (0: none). Linear accelerations average out over it (a push is followed by a stop), gravity does
    not, so the gain can be higher. BROAD 6D inclination at gain 0.5: 0.71 deg with 1 s, 0.64 with 3 s."""
    accel_norm_tolerance_mps2: float = 1e9
    """Gating on the reading's norm, m/s^2: the correction is weighted by 1 - | |a| - g | / this,
    so a reading whose norm is this far from g or farther is not used (`accel_rejected`).
    1e9 (default): no norm gating; on BROAD any tolerance measured worse (see accuracy.py)."""
    accel_reject_deg: float = 180.0
    """A reading more than this many degrees away from the estimated up is not used for tilt, deg
    (180: never). Only after the start-up phase."""
    rejection_timeout_s: float = 5.0
    """After this long of continuous accelerometer rejection the readings are used again, s."""
    mag_gain_per_s: float = 0.04
    """Magnetometer heading correction gain, 1/s: heading errors decay with time constant 1/gain
    (the first reading sets the heading at once). BROAD 9D total RMSE (with the accelerometer
    low-pass): 3.08 deg at 0.01, 2.37 at 0.02, 2.09 at 0.04, 2.17 at 0.06, 2.52 at 0.1."""
    mag_hold_s: float = 0.5
    """The filter stays in 9D mode while the last accepted magnetometer reading is at most this old, s."""
    mag_norm_tolerance: float = 0.1
    """Relative deviation of the field's norm from the reference that counts as a disturbance (0.1 = 10 %)."""
    mag_dip_tolerance_deg: float = 10.0
    """Deviation of the field's dip (inclination) angle from the reference that counts as a disturbance, deg."""
    mag_ref_time_constant_s: float = 30.0
    """How fast the reference norm and dip follow undisturbed readings, s."""
    mag_new_field_s: float = 20.0
    """A disturbance lasting this long becomes the new reference field, s."""
    declination_deg: float = 0.0
    """Magnetic declination (magnetic north east of true north positive), deg: heading is to true north."""
    rest: RestParams = field(default_factory=RestParams)
    """Rest detection thresholds (see gateway/filters/rest_detector.py)."""


class ComplementaryFilter(OrientationFilter):
    name = "complementary"
    Params = ComplementaryParams

    def __init__(self, params: ComplementaryParams | None = None) -> None:
        super().__init__(params)
        self.bias_radps: Vector3 = (0.0, 0.0, 0.0)
        self.rest = RestDetector(self.params.rest)
        self.elapsed_s = 0.0
        self.tilt_error_deg = 0.0
        self.accel_rejected = False
        self._rejected_s = 0.0
        self._accel_world_lp: Vector3 | None = None
        # magnetometer state
        self.mag_disturbed = False
        self.heading_error_deg = 0.0
        self._heading_set = False
        self._last_mag_t_s: float | None = None      # last reading (accepted or not)
        self._accepted = MagHold(self.params.mag_hold_s)  # the last accepted reading
        self._mag_ref: tuple[float, float] | None = None  # (norm uT, dip rad)
        self._disturbed_s = 0.0

    # ------------------------------------------------------------------ update

    def update(self, t_s: float, gyro_radps: Vector3, accel_mps2: Vector3,
               mag_uT: Vector3 | None = None) -> Quaternion:
        # every assignment of self.q goes through normalize: it is unit, or the update raised
        try:
            return self._update(t_s, gyro_radps, accel_mps2, mag_uT)
        except NUMERIC_ERRORS as exc:
            return self._recover(error_reason(exc))

    def _update(self, t_s: float, gyro_radps: Vector3, accel_mps2: Vector3, mag_uT: Vector3 | None) -> Quaternion:
        dt = self._step(t_s, accel_mps2)
        if dt is None:
            if mag_uT is not None and self._last_t_s is not None:
                self._mag_correction(t_s, mag_uT)
            return self.q
        self.elapsed_s += dt
        if self.params.estimate_bias:
            self._estimate_bias(dt, gyro_radps, accel_mps2)
        bx, by, bz = self.bias_radps
        rate = (gyro_radps[0] - bx, gyro_radps[1] - by, gyro_radps[2] - bz)
        cx, cy, cz = self._tilt_correction(dt, accel_mps2)
        self.q = integrate_body_rate(self.q, (rate[0] + cx, rate[1] + cy, rate[2] + cz), dt)
        if mag_uT is not None:
            self._mag_correction(t_s, mag_uT)
        return self.q

    def _use_mag_reference(self, norm_uT: float, dip_deg: float) -> bool:
        """The reference the gating compares readings with, from the start (it goes on refining it)."""
        self._mag_ref = (norm_uT, math.radians(dip_deg))
        return True

    def health_state(self) -> FilterHealth:
        p = self.params
        if self._accepted.recent(self._last_t_s):
            heading = "ok"
        elif self.mag_disturbed and self._last_mag_t_s is not None and self._last_t_s is not None \
                and self._last_t_s - self._last_mag_t_s <= p.mag_hold_s:
            heading = "disturbed"
        else:
            heading = "none"
        gating = p.accel_norm_tolerance_mps2 < 1e9 or p.accel_reject_deg < 180.0
        return FilterHealth(heading, self.accel_rejected if gating else None,
                            self.rest.at_rest if p.estimate_bias else None, self._in_startup())

    def _in_startup(self) -> bool:
        return self.elapsed_s < self.params.startup_s

    def _gain(self) -> float:
        p = self.params
        if self._in_startup():
            return p.startup_gain_per_s
        return p.rest_gain_per_s if self.rest.at_rest else p.gain_per_s

    # ------------------------------------------------------------------ gyro bias

    def _estimate_bias(self, dt: float, gyro_radps: Vector3, accel_mps2: Vector3) -> None:
        if not self.rest.update(dt, gyro_radps, accel_mps2):
            return
        alpha = min(1.0, dt / self.params.bias_time_constant_s)
        lp = self.rest.gyro_mean_radps
        b = self.bias_radps
        self._set_bias(b[0] + alpha * (lp[0] - b[0]),
                       b[1] + alpha * (lp[1] - b[1]),
                       b[2] + alpha * (lp[2] - b[2]))

    def _set_bias(self, bx: float, by: float, bz: float) -> None:
        c = self.params.bias_clip_radps
        self.bias_radps = (max(-c, min(c, bx)), max(-c, min(c, by)), max(-c, min(c, bz)))

    # ------------------------------------------------------------------ accelerometer

    def _tilt_correction(self, dt: float, accel_mps2: Vector3) -> Vector3:
        p = self.params
        ax, ay, az = rotate(self.q, accel_mps2)
        n = math.sqrt(ax * ax + ay * ay + az * az)
        if n == 0.0 or not math.isfinite(n):
            self.accel_rejected = True
            return (0.0, 0.0, 0.0)
        # the reading's angle from the estimated up (for gating), its norm (for gating too)
        angle_deg = math.degrees(math.atan2(math.hypot(ax, ay), az))
        self.tilt_error_deg = angle_deg
        startup = self._in_startup()
        weight = 1.0 if startup else max(0.0, 1.0 - abs(n - STANDARD_GRAVITY_M_S2) / p.accel_norm_tolerance_mps2)
        reject = not startup and (weight == 0.0 or angle_deg > p.accel_reject_deg)
        if reject:
            self._rejected_s += dt
            if self._rejected_s <= p.rejection_timeout_s:
                self.accel_rejected = True
                return (0.0, 0.0, 0.0)
            weight = 1.0  # timed out: trust the accelerometer again
        else:
            self._rejected_s = 0.0
        # (only accepted readings enter the low-pass)
        if p.accel_lowpass_s > 0.0 and not self._in_startup():
            lx, ly, lz = self._accel_world_lp or (ax, ay, az)
            alpha = min(1.0, dt / p.accel_lowpass_s)
            lx, ly, lz = self._accel_world_lp = (lx + alpha * (ax - lx), ly + alpha * (ay - ly), lz + alpha * (az - lz))
        else:
            lx, ly, lz = ax, ay, az
        nl = math.sqrt(lx * lx + ly * ly + lz * lz) or 1.0
        # error = (a_world / |a|) x up, up = (0, 0, 1); its length is sin(angle)
        ex, ey = ly / nl, -lx / nl
        self.accel_rejected = False
        cx, cy, cz = rotate_inverse(self.q, (ex, ey, 0.0))
        if p.estimate_bias and p.bias_gain_per_s2 > 0.0 and not startup:
            ki = p.bias_gain_per_s2 * dt
            b = self.bias_radps
            self._set_bias(b[0] - ki * cx, b[1] - ki * cy, b[2] - ki * cz)
        k = self._gain() * weight
        return (k * cx, k * cy, k * cz)

    # ------------------------------------------------------------------ magnetometer

    def _mag_correction(self, t_s: float, mag_uT: Vector3) -> None:
        p = self.params
        mx, my, mz = rotate(self.q, mag_uT)  # the field in the world frame, with the current tilt
        horizontal = math.hypot(mx, my)
        norm = math.sqrt(horizontal * horizontal + mz * mz)
        last, self._last_mag_t_s = self._last_mag_t_s, t_s
        if not (norm > 0.0 and math.isfinite(norm)) or horizontal == 0.0:
            self.mag_disturbed = True
            return
        step = min(t_s - last, p.mag_hold_s) if last is not None else 0.0
        step = max(step, 0.0)
        dip = math.atan2(-mz, horizontal)
        if not self._check_field(norm, dip, step):
            return
        self._accepted.offer(t_s, mag_uT)
        # heading error: angle from magnetic north (rotated by the declination) to the horizontal field,
        # positive counter-clockwise seen from above; removed by a rotation about world Up
        d = math.radians(p.declination_deg)
        err = math.atan2(mx * math.cos(d) - my * math.sin(d), my * math.cos(d) + mx * math.sin(d))
        self.heading_error_deg = math.degrees(err)
        if not self._heading_set:
            turn = err
            self._heading_set = True
        else:
            k = p.startup_gain_per_s if self._in_startup() else p.mag_gain_per_s
            turn = err * min(1.0, k * step)
        if turn != 0.0:
            self.q = normalize(multiply(yaw_rotation(turn), self.q))

    def _check_field(self, norm: float, dip: float, step: float) -> bool:
        """True if the reading agrees with the reference field (and then refines the reference)."""
        p = self.params
        if self._mag_ref is None:
            self._mag_ref = (norm, dip)
        ref_norm, ref_dip = self._mag_ref
        disturbed = (abs(norm / ref_norm - 1.0) > p.mag_norm_tolerance
                     or abs(math.degrees(dip - ref_dip)) > p.mag_dip_tolerance_deg)
        if disturbed:
            self._disturbed_s += step
            if self._disturbed_s < p.mag_new_field_s:
                self.mag_disturbed = True
                return False
            self._mag_ref = ref_norm, ref_dip = (norm, dip)  # a lasting change: the new normal
        self._disturbed_s = 0.0
        self.mag_disturbed = False
        alpha = min(1.0, step / p.mag_ref_time_constant_s)
        self._mag_ref = (ref_norm + alpha * (norm - ref_norm), ref_dip + alpha * (dip - ref_dip))
        return True

    def health(self) -> dict:
        return {
            **self.health_flags(),
            "gyro_bias_radps": list(self.bias_radps),
            "tilt_error_deg": self.tilt_error_deg,
            "heading_error_deg": self.heading_error_deg,
            **self._reset_health(),
        }
