"""The one record that flows through the gateway: source -> filter -> hub.

Units are SI and in the field names: seconds, m/s^2, rad/s, microtesla.
Quaternions are (w, x, y, z) tuples, unit length, rotating sensor-frame vectors
into the ENU world frame (x east, y north, z up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .full_scales import ACCEL_FS_G, GYRO_FS_DPS, MAG_FS_GAUSS
from .units import STANDARD_GRAVITY_M_S2, UT_PER_GAUSS

Vector3 = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]  # w, x, y, z


@dataclass(frozen=True, slots=True)
class ImuSample:
    """One sample from a source.

    A raw source (simulator, CSV replay, binary firmware) fills the sensor fields;
    a source that sends an already fused orientation (the thesis firmware's
    `w x y z` lines) fills `quat` and leaves the sensor fields None.
    """

    t_s: float  # sensor time, seconds (device clock, or arrival time if the device sends none)
    accel_mps2: Vector3 | None = None
    gyro_radps: Vector3 | None = None
    mag_uT: Vector3 | None = None  # None: no magnetometer, or no new reading
    quat: Quaternion | None = None  # orientation already fused upstream (w, x, y, z)
    seq: int | None = None  # the source's own sequence number, if it has one

    @property
    def has_raw(self) -> bool:
        return self.accel_mps2 is not None and self.gyro_radps is not None


# Physical limits: a reading beyond one of these is no reading (a decoding fault, a broken sensor, an
# attacker), never a motion. The full scales are the largest the board's chips can be set to; the
# limits allow twice that, so a slightly mis-scaled reading still passes.
ACCEL_FULL_SCALE_MPS2 = max(ACCEL_FS_G) * STANDARD_GRAVITY_M_S2  # +-16 g (full_scales.py)
GYRO_FULL_SCALE_RADPS = math.radians(max(GYRO_FS_DPS))  # +-2000 dps
MAG_FULL_SCALE_UT = max(MAG_FS_GAUSS) * UT_PER_GAUSS  # +-8.1 gauss
MARGIN = 2.0
ACCEL_LIMIT_MPS2 = MARGIN * ACCEL_FULL_SCALE_MPS2  # per axis
GYRO_LIMIT_RADPS = MARGIN * GYRO_FULL_SCALE_RADPS
MAG_LIMIT_UT = MARGIN * MAG_FULL_SCALE_UT
QUAT_NORM_MIN, QUAT_NORM_MAX = 0.5, 1.5  # a fused quaternion must be about unit length to be trusted
MAX_SEQ = 2**53  # above this a JSON number (a JavaScript double) cannot hold every integer


def sample_problem(sample: ImuSample) -> str | None:
    """Why this sample is no reading (e.g. "gyro out of range", "non-finite accel", "quaternion norm 0"),
    or None if every field is finite and within the sensors' limits. Cheap: called per sample."""
    if not math.isfinite(sample.t_s):
        return "non-finite time"
    v = sample.accel_mps2
    if v is not None and not _within(v, ACCEL_LIMIT_MPS2):
        return _out_of_range(v, "accel")
    v = sample.gyro_radps
    if v is not None and not _within(v, GYRO_LIMIT_RADPS):
        return _out_of_range(v, "gyro")
    v = sample.mag_uT
    if v is not None and not _within(v, MAG_LIMIT_UT):
        return _out_of_range(v, "mag")
    q = sample.quat
    if q is not None:
        w, x, y, z = q
        if not _QUAT_NORM2_MIN <= w * w + x * x + y * y + z * z <= _QUAT_NORM2_MAX:  # NaN fails too
            if not all(math.isfinite(c) for c in q):
                return "non-finite quaternion"
            return f"quaternion norm {math.sqrt(w * w + x * x + y * y + z * z):.3g}"
    seq = sample.seq
    if seq is not None and not 0 <= seq < MAX_SEQ:
        return "seq out of range"
    return None


_QUAT_NORM2_MIN, _QUAT_NORM2_MAX = QUAT_NORM_MIN ** 2, QUAT_NORM_MAX ** 2


def _within(v: Vector3, limit: float) -> bool:
    x, y, z = v
    return -limit <= x <= limit and -limit <= y <= limit and -limit <= z <= limit  # False for NaN


def _out_of_range(v, what: str) -> str:
    return f"{what} out of range" if all(math.isfinite(c) for c in v) else f"non-finite {what}"


def first_bad_row(t_s, accel_mps2, gyro_radps, mag_uT=None) -> tuple[int, str] | None:
    """`sample_problem` over whole arrays (N, N x 3; NaN rows of mag_uT are "no reading"): the index
    of the first row with a problem and the problem, or None."""
    import numpy as np

    checks = [(np.asarray(t_s, dtype=float)[:, None], np.inf, "time")]
    checks += [(np.asarray(a, dtype=float), limit, what) for a, limit, what in
               ((accel_mps2, ACCEL_LIMIT_MPS2, "accel"), (gyro_radps, GYRO_LIMIT_RADPS, "gyro")) if a is not None]
    if mag_uT is not None:
        m = np.asarray(mag_uT, dtype=float)
        no_reading = np.isnan(m).any(axis=1)[:, None]  # as `read_arrays` writes an empty cell
        checks.append((np.where(no_reading, 0.0, m), MAG_LIMIT_UT, "mag"))
    first: tuple[int, str] | None = None
    for values, limit, what in checks:
        non_finite = ~np.isfinite(values).all(axis=1)
        out = non_finite | (np.abs(np.where(non_finite[:, None], 0.0, values)) > limit).any(axis=1)
        if out.any():
            i = int(np.flatnonzero(out)[0])
            if first is None or i < first[0]:
                first = (i, f"non-finite {what}" if non_finite[i] else f"{what} out of range")
    return first
