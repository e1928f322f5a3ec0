"""`Calibration`: one device's calibration, its JSON form, and `apply()` for the hot path.

Order and math of `apply(sample)` (all in plain floats, precomputed at construction):

1. gyro   (board frame):  g1 = g - b_g                         b_g: gyro_offset_radps
2. accel  (board frame):  a1 = C_a (a - o_a)                   o_a: accel.offset_mps2;
                          C_a = diag(1 / scale) (six-position fit, reading = scale * true + offset)
                          or accel.matrix (full fit, true = matrix (reading - offset))
3. mag    (board frame):  m1 = W (m - h)                       h: mag.hard_iron_uT, W: mag.soft_iron
                          (|m1| = field_uT in every orientation; see mag_ellipsoid.py)
4. mounting (board -> object frame), the same for the three:  v2 = R v1
                          R: the signed permutation of mounting.alignment (see mounting.py)
A part that is not calibrated (None) is the identity. A sample that carries a fused quaternion
(a source that fuses on the device) gets q2 = q (x) conj(q_R) instead (its orientation turned
into the object frame); sensor fields that are None stay None.

The heading offset acts on the fused orientation, after the filter: `orient(q)` returns
yaw(heading_offset_deg) (x) q (see mounting.py), so it is not part of `apply()`.

JSON (version 1)::

    {"version": 1, "device": "ID", "created_unix_s": 1700000000.0,
     "gyro_offset_radps": [x, y, z] | null,
     "accel": {"offset_mps2": [3], "scale": [3]  (or "matrix": 3x3), "quality": {...}} | null,
     "mag": {"hard_iron_uT": [3], "soft_iron": 3x3, "field_uT": B, "quality": {...}} | null,
     "mounting": {"alignment": "+x+y+z", "heading_offset_deg": 0.0},
     "board": {"chips": "a33-gd7-m48"}  (optional: the sensors' ids from the INFO of the board it was made on)}
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field

from ..quaternion import conjugate, multiply, yaw_rotation
from ..sample import ACCEL_FULL_SCALE_MPS2, GYRO_FULL_SCALE_RADPS, MAG_FULL_SCALE_UT, ImuSample, Quaternion
from . import mounting as _m
from .errors import CalibrationError

FORMAT_VERSION = 1
# Plausibility of a loaded calibration: an offset beyond the sensor's full scale cannot have been
# measured; a scale or matrix far from magnitude 1 (any singular value outside this band) is no
# calibration of these chips (the six-position fit itself refuses scales outside 0.5..1.5).
GAIN_MIN, GAIN_MAX = 0.5, 2.0
FIELD_MAX_UT = MAG_FULL_SCALE_UT
# Every number in a file is finite and within +-NUMBER_MAX (no figure of a calibration comes near it:
# offsets are within the full scales, gains near 1, qualities percentages, counts or degrees), so what
# the gateway serves from one (hello, config, stats) keeps the protocol's rules; created_unix_s is a time
# before 2100 (the schema's CalibrationSummary.created_unix_s says the same).
NUMBER_MAX = 1e6
CREATED_MAX_UNIX_S = 4102444800.0  # 2100-01-01T00:00:00Z


def _numbers_bounded(value, where: str = "") -> None:
    """CalibrationError naming the first number in a parsed file that is not finite or beyond NUMBER_MAX."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return
    if isinstance(value, (int, float)):
        if not math.isfinite(value) or abs(value) > NUMBER_MAX:
            raise CalibrationError(f"{where or 'a value'}: {value!r:.40} is not a number a calibration holds "
                                   f"(finite, within +-{NUMBER_MAX:g})")
        return
    if isinstance(value, dict):
        for key, v in value.items():
            if key == "created_unix_s" and not where:
                continue  # (its own range: CREATED_MAX_UNIX_S)
            _numbers_bounded(v, f"{where}.{key}" if where else str(key)[:40])
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _numbers_bounded(v, f"{where}[{i}]")


def _offset(value, what: str, full_scale: float, unit: str) -> tuple[float, float, float]:
    v = _vec(value, what)
    if max(abs(c) for c in v) > full_scale:
        raise CalibrationError(f"{what}: {[float(f'{c:.4g}') for c in v]} is beyond the sensor's full scale "
                               f"(+-{full_scale:.4g} {unit}): not a calibration of this board")
    return v


def _gains_plausible(gains, what: str) -> None:
    if not all(GAIN_MIN <= abs(g) <= GAIN_MAX for g in gains):
        raise CalibrationError(f"{what}: gains {[float(f'{g:.4g}') for g in gains]} are not within "
                               f"{GAIN_MIN}..{GAIN_MAX}: not a calibration of this board")


def _singular_values(m, what: str = "matrix") -> list[float]:
    """The matrix's singular values; a matrix numpy cannot take (it would only warn) is one line."""
    import numpy as np
    try:
        with np.errstate(all="raise"):
            return [float(v) for v in np.linalg.svd(np.asarray(m, dtype=float), compute_uv=False)]
    except (FloatingPointError, np.linalg.LinAlgError, ValueError) as exc:
        raise CalibrationError(f"{what}: not a usable matrix ({exc})") from None


def _vec(value, what: str) -> tuple[float, float, float]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise CalibrationError(f"{what}: expected 3 numbers, got {value!r:.60}") from None
    if len(out) != 3 or not all(math.isfinite(v) for v in out):
        raise CalibrationError(f"{what}: expected 3 finite numbers, got {value!r:.60}")
    return out


def _mat(value, what: str) -> tuple[tuple[float, float, float], ...]:
    try:
        rows = tuple(_vec(r, what) for r in value)
    except CalibrationError:
        raise CalibrationError(f"{what}: expected a 3x3 matrix of finite numbers") from None
    if len(rows) != 3:
        raise CalibrationError(f"{what}: expected a 3x3 matrix, got {len(rows)} rows")
    return rows


CHIPS_PATTERN = re.compile(r"a[0-9a-f]{2}-g[0-9a-f]{2}-m[0-9a-f]{2}")  # store.chips_of


@dataclass
class Calibration:
    device: str
    created_unix_s: float = field(default_factory=time.time)
    gyro_offset_radps: tuple[float, float, float] | None = None
    accel_offset_mps2: tuple[float, float, float] | None = None
    accel_scale: tuple[float, float, float] | None = None
    accel_matrix: tuple[tuple[float, float, float], ...] | None = None
    accel_quality: dict | None = None
    mag_hard_iron_uT: tuple[float, float, float] | None = None
    mag_soft_iron: tuple[tuple[float, float, float], ...] | None = None
    mag_field_uT: float | None = None
    mag_dip_deg: float | None = None  # the field's dip below the horizon (mag_dip.py); None: not measured
    mag_quality: dict | None = None
    alignment: str = _m.IDENTITY
    heading_offset_deg: float = 0.0
    chips: str | None = None  # the board's sensors when it was made (store.chips_of an INFO); None: not known

    def __post_init__(self) -> None:
        self.alignment = _m.normalize_name(self.alignment)
        self.heading_offset_deg = _m.parse_heading_offset(self.heading_offset_deg)
        self._compile()

    # ------------------------------------------------------------------ the hot path
    def _compile(self) -> None:
        """Precomputes the per-sample constants (call again after changing a field)."""
        self._g = self.gyro_offset_radps or (0.0, 0.0, 0.0)
        self._oa = self.accel_offset_mps2 or (0.0, 0.0, 0.0)
        if self.accel_matrix is not None:
            ca = self.accel_matrix
        elif self.accel_scale is not None:
            sx, sy, sz = self.accel_scale
            if min(abs(sx), abs(sy), abs(sz)) < 1e-6:
                raise CalibrationError("accel scale must not be 0")
            ca = ((1.0 / sx, 0.0, 0.0), (0.0, 1.0 / sy, 0.0), (0.0, 0.0, 1.0 / sz))
        else:
            ca = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        self._h = self.mag_hard_iron_uT or (0.0, 0.0, 0.0)
        w = self.mag_soft_iron or ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        r = _m.alignment_matrix(self.alignment)
        # fold the mounting into the matrices: v2 = R C (v - o)
        self._ca = _flat(_matmul(r, ca))
        self._w = _flat(_matmul(r, w))
        self._r = _flat(r)
        self._identity_r = self.alignment == _m.IDENTITY
        self._q_r_conj = conjugate(_m.matrix_to_quaternion(r))
        self._q_heading = yaw_rotation(math.radians(self.heading_offset_deg))

    def apply(self, s: ImuSample) -> ImuSample:
        """The calibrated sample in the object frame (see the module docstring)."""
        a, g, m, q = s.accel_mps2, s.gyro_radps, s.mag_uT, s.quat
        if g is not None:
            r = self._r
            o = self._g
            x, y, z = g[0] - o[0], g[1] - o[1], g[2] - o[2]
            g = (r[0] * x + r[1] * y + r[2] * z, r[3] * x + r[4] * y + r[5] * z, r[6] * x + r[7] * y + r[8] * z)
        if a is not None:
            c = self._ca
            o = self._oa
            x, y, z = a[0] - o[0], a[1] - o[1], a[2] - o[2]
            a = (c[0] * x + c[1] * y + c[2] * z, c[3] * x + c[4] * y + c[5] * z, c[6] * x + c[7] * y + c[8] * z)
        if m is not None:
            c = self._w
            o = self._h
            x, y, z = m[0] - o[0], m[1] - o[1], m[2] - o[2]
            m = (c[0] * x + c[1] * y + c[2] * z, c[3] * x + c[4] * y + c[5] * z, c[6] * x + c[7] * y + c[8] * z)
        if q is not None and not self._identity_r:
            q = multiply(q, self._q_r_conj)
        return ImuSample(s.t_s, a, g, m, q, s.seq)

    def orient(self, q: Quaternion) -> Quaternion:
        """The fused orientation with the heading offset: yaw(offset) (x) q."""
        if self.heading_offset_deg == 0.0:
            return q
        return multiply(self._q_heading, q)

    # ------------------------------------------------------------------ parts
    @property
    def parts(self) -> list[str]:
        out = []
        if self.gyro_offset_radps is not None:
            out.append("gyro")
        if self.accel_offset_mps2 is not None:
            out.append("accel")
        if self.mag_hard_iron_uT is not None:
            out.append("mag")
        if self.alignment != _m.IDENTITY or self.heading_offset_deg != 0.0:
            out.append("mounting")
        return out

    def set_gyro_offset(self, offset_radps) -> None:
        """For the live estimator: a new zero-rate offset (board frame)."""
        self.gyro_offset_radps = _vec(offset_radps, "gyro offset")
        self._g = self.gyro_offset_radps

    def set_accel(self, fit) -> None:
        self.accel_offset_mps2 = tuple(fit.offset_mps2)
        self.accel_scale = None if fit.scale is None else tuple(fit.scale)
        self.accel_matrix = None if fit.matrix is None else tuple(tuple(r) for r in fit.matrix)
        self.accel_quality = dict(fit.quality)
        self._compile()

    def set_mag(self, fit, dip_deg: float | None = None) -> None:
        self.mag_hard_iron_uT = tuple(fit.hard_iron_uT)
        self.mag_soft_iron = tuple(tuple(r) for r in fit.soft_iron)
        self.mag_field_uT = float(fit.field_uT)
        self.mag_dip_deg = None if dip_deg is None else float(dip_deg)
        self.mag_quality = dict(fit.quality)
        self._compile()

    def set_mounting(self, alignment: str | None = None, heading_offset_deg: float | None = None) -> None:
        if alignment is not None:
            self.alignment = _m.normalize_name(alignment)
        if heading_offset_deg is not None:
            self.heading_offset_deg = _m.parse_heading_offset(heading_offset_deg)
        self._compile()

    # ------------------------------------------------------------------ JSON
    def to_json(self) -> dict:
        accel = None
        if self.accel_offset_mps2 is not None:
            accel = {"offset_mps2": list(self.accel_offset_mps2)}
            if self.accel_matrix is not None:
                accel["matrix"] = [list(r) for r in self.accel_matrix]
            else:
                accel["scale"] = list(self.accel_scale or (1.0, 1.0, 1.0))
            accel["quality"] = self.accel_quality or {}
        mag = None
        if self.mag_hard_iron_uT is not None:
            mag = {"hard_iron_uT": list(self.mag_hard_iron_uT),
                   "soft_iron": [list(r) for r in (self.mag_soft_iron or ((1, 0, 0), (0, 1, 0), (0, 0, 1)))],
                   "field_uT": self.mag_field_uT, "quality": self.mag_quality or {}}
            if self.mag_dip_deg is not None:
                mag["dip_deg"] = self.mag_dip_deg
        return {
            "version": FORMAT_VERSION,
            "device": self.device,
            "created_unix_s": self.created_unix_s,
            "gyro_offset_radps": None if self.gyro_offset_radps is None else list(self.gyro_offset_radps),
            "accel": accel,
            "mag": mag,
            "mounting": {"alignment": self.alignment, "heading_offset_deg": self.heading_offset_deg},
            **({"board": {"chips": self.chips}} if self.chips else {}),
        }

    @classmethod
    def from_json(cls, d) -> "Calibration":
        """Validates a parsed JSON object; CalibrationError (one line) for anything wrong."""
        if not isinstance(d, dict) or "version" not in d or "device" not in d:
            raise CalibrationError("not an imuscope calibration file (no version / device)")
        if d["version"] != FORMAT_VERSION:
            raise CalibrationError(f"calibration format version {d['version']!r:.40} is not supported "
                                   f"(this gateway reads version {FORMAT_VERSION})")
        if not isinstance(d["device"], str) or not d["device"]:
            raise CalibrationError("device must be a non-empty string")
        _numbers_bounded(d)
        kw: dict = {"device": d["device"]}
        created = d.get("created_unix_s", 0.0)
        if not isinstance(created, (int, float)) or isinstance(created, bool) or not math.isfinite(created):
            raise CalibrationError(f"created_unix_s must be a number, got {created!r:.40}")
        if not 0.0 <= created <= CREATED_MAX_UNIX_S:
            raise CalibrationError(f"created_unix_s: {created:.6g} is not a time this calibration can have been made "
                                   f"(0..{CREATED_MAX_UNIX_S:.0f}, before 2100)")
        kw["created_unix_s"] = float(created)
        if d.get("gyro_offset_radps") is not None:
            kw["gyro_offset_radps"] = _offset(d["gyro_offset_radps"], "gyro_offset_radps", GYRO_FULL_SCALE_RADPS, "rad/s")
        accel = d.get("accel")
        if accel is not None:
            if not isinstance(accel, dict) or "offset_mps2" not in accel:
                raise CalibrationError("accel must be an object with offset_mps2 and scale or matrix")
            kw["accel_offset_mps2"] = _offset(accel["offset_mps2"], "accel.offset_mps2", ACCEL_FULL_SCALE_MPS2, "m/s^2")
            if "matrix" in accel:
                kw["accel_matrix"] = _mat(accel["matrix"], "accel.matrix")
                if abs(_m.determinant(kw["accel_matrix"])) < 1e-6:
                    raise CalibrationError("accel.matrix is singular")
                _gains_plausible(_singular_values(kw["accel_matrix"], "accel.matrix"), "accel.matrix")
            elif "scale" in accel:
                kw["accel_scale"] = _vec(accel["scale"], "accel.scale")
                if min(abs(v) for v in kw["accel_scale"]) < 1e-6:
                    raise CalibrationError("accel.scale must not be 0")
                _gains_plausible(kw["accel_scale"], "accel.scale")
            else:
                raise CalibrationError("accel needs scale or matrix")
            kw["accel_quality"] = accel.get("quality") if isinstance(accel.get("quality"), dict) else {}
        mag = d.get("mag")
        if mag is not None:
            if not isinstance(mag, dict) or "hard_iron_uT" not in mag or "soft_iron" not in mag:
                raise CalibrationError("mag must be an object with hard_iron_uT and soft_iron")
            kw["mag_hard_iron_uT"] = _offset(mag["hard_iron_uT"], "mag.hard_iron_uT", MAG_FULL_SCALE_UT, "uT")
            kw["mag_soft_iron"] = _mat(mag["soft_iron"], "mag.soft_iron")
            if abs(_m.determinant(kw["mag_soft_iron"])) < 1e-6:
                raise CalibrationError("mag.soft_iron is singular")
            _gains_plausible(_singular_values(kw["mag_soft_iron"], "mag.soft_iron"), "mag.soft_iron")
            b = mag.get("field_uT")
            if b is not None and (not isinstance(b, (int, float)) or isinstance(b, bool) or not math.isfinite(b)):
                raise CalibrationError(f"mag.field_uT must be a number, got {str(b)[:40]!r}")
            if b is not None and not 0.0 < b <= FIELD_MAX_UT:
                raise CalibrationError(f"mag.field_uT: {b:.4g} uT is not a field the magnetometer can measure "
                                       f"(0..{FIELD_MAX_UT:g} uT)")
            kw["mag_field_uT"] = None if b is None else float(b)
            dip = mag.get("dip_deg")
            if dip is not None and (not isinstance(dip, (int, float)) or isinstance(dip, bool)
                                    or not math.isfinite(dip) or not -90.0 <= dip <= 90.0):
                raise CalibrationError(f"mag.dip_deg must be an angle within +-90 deg, got {str(dip)[:40]!r}")
            kw["mag_dip_deg"] = None if dip is None else float(dip)
            kw["mag_quality"] = mag.get("quality") if isinstance(mag.get("quality"), dict) else {}
        mnt = d.get("mounting") or {}
        if not isinstance(mnt, dict):
            raise CalibrationError("mounting must be an object")
        align = mnt.get("alignment", _m.IDENTITY)
        kw["alignment"] = _m.alignment_name(align) if isinstance(align, list) else align
        kw["heading_offset_deg"] = mnt.get("heading_offset_deg", 0.0)
        board = d.get("board")
        if board is not None:
            chips = board.get("chips") if isinstance(board, dict) else None
            if not isinstance(chips, str) or not CHIPS_PATTERN.fullmatch(chips):
                raise CalibrationError(f"board.chips must read like a33-gd7-m48 (the board's sensor ids), got "
                                       f"{str(chips)[:40]!r}")
            kw["chips"] = chips
        return cls(**kw)

    def summary(self) -> dict:
        """Small JSON-friendly state for the dashboard / hello message."""
        return {
            "device": self.device,
            "created_unix_s": self.created_unix_s,
            "parts": self.parts,
            "gyro_offset_dps": None if self.gyro_offset_radps is None
            else [round(math.degrees(v), 3) for v in self.gyro_offset_radps],
            "accel": None if self.accel_offset_mps2 is None else {"quality": self.accel_quality},
            "mag": None if self.mag_hard_iron_uT is None else
            {"field_uT": self.mag_field_uT, "dip_deg": self.mag_dip_deg, "hard_iron_uT": list(self.mag_hard_iron_uT), "quality": self.mag_quality},
            "mounting": {"alignment": self.alignment, "heading_offset_deg": self.heading_offset_deg},
        }


def _matmul(a, b):
    return tuple(tuple(sum(float(a[i][k]) * float(b[k][j]) for k in range(3)) for j in range(3)) for i in range(3))


def _flat(m) -> tuple[float, ...]:
    return tuple(float(v) for row in m for v in row)

