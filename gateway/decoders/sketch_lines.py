"""The text lines of the sketches owners of this breakout already run: the Adafruit_AHRS examples for
the LSM303DLHC + L3GD20 board and PJRC MotionCal's calibration sketch (../shared/notes/field-formats.md).

Line kinds (CRLF, ASCII; a kind is told by its prefix):

- `Raw:AX,AY,AZ,GX,GY,GZ,MX,MY,MZ`, nine integers (calibration.ino, for MotionCal), in MotionCal's
  units: accel 8192 per g with g = 9.8 m/s^2 (the sketch divides by 9.8), gyro 16 per deg/s,
  mag 10 per uT. The sketch truncates toward zero, so a value is within one unit of the reading.
- `Raw: ax, ay, az, gx, gy, gz, mx, my, mz`, nine decimals (calibrated_orientation.ino): accel m/s^2,
  gyro deg/s, mag uT. A line is the integer variant when none of its numbers has a decimal point.
- `Uni:ax,ay,az,gx,gy,gz,mx,my,mz`, nine decimals in SI (calibration.ino): m/s^2, rad/s, uT. The
  sketch prints a `Uni:` line after each integer `Raw:` line for the same reading: once a `Uni:` line
  has come, integer `Raw:` lines are not used again (the reading would be there twice; `Uni:` has
  the finer gyro resolution).
- `Orientation: A B C` (space or ", " separated, degrees, optionally after `MILLIS - `), in one of
  two orders (EULER_ORDERS; the decoder's `euler_order`, default "hpr"):
    "hpr": heading pitch roll, as calibrated_orientation.ino and ahrs_fusion_usb.ino print them from
           the Adafruit_AHRS Mahony / Madgwick filters: heading is their getYaw(), the filter's yaw
           + 180 deg, the yaw measured counter-clockwise about up from magnetic north;
    "rph": roll pitch heading, as ahrs_9dof.ino prints them from Adafruit_Simple_AHRS: heading is
           0 at magnetic north, counter-clockwise about up.
  In both, roll and pitch are the intrinsic Z-Y'-X'' angles this project uses (README: Conventions),
  so yaw (ENU, 0 = sensor x east) = heading - 90 deg ("hpr") or heading + 90 deg ("rph").
- `Quaternion: w, x, y, z` (newer calibrated_orientation.ino): the same filters' quaternion, which
  rotates sensor vectors into a north-west-up frame; turned into ENU (a 90 deg yaw).
- Known lines that carry no sample: `Cal1:` / `Cal2:` (the calibration the sketch holds; the last
  ones are kept in `calibration_lines`), `Took N ms`. Anything else (banners, sensor details) is an
  unknown line: counted, never fatal.

A stream that sends orientation (`Orientation:` or `Quaternion:`) fuses on the board: from its first
such line on, `fused` is True, its orientations are passed on as they come (no filter runs) with the
latest sensor reading attached for the charts, and when it sends both kinds only the quaternions are
used. A stream of sensor lines only gives raw samples, which go through calibration and the filter.
When ORPHANS_TO_UNFUSE readings in a row come with no orientation between them (the board was
reflashed with a sketch that prints none; one damaged line is not enough), the stream is raw again.

Values are checked like the serial protocol's: finite, and within twice the largest full scale of the chips
(sample.py); a quaternion must be about unit length. A line that fails is counted in
`lines_rejected` and skipped. The lines carry no time: `feed(data, t_s)` stamps what they complete
with the arrival time t_s.
"""

from __future__ import annotations

import math
import re

from ..quaternion import QuaternionError, from_euler_deg, multiply, normalize, yaw_rotation
from ..sample import (ACCEL_LIMIT_MPS2, GYRO_LIMIT_RADPS, MAG_LIMIT_UT, QUAT_NORM_MAX, QUAT_NORM_MIN, ImuSample,
                      Quaternion, Vector3)
from ..units import RAD_PER_DEG
from .lines import LineSplitter

MAX_LINE_BYTES = 160
EULER_ORDERS = {"hpr": "heading pitch roll (Adafruit_AHRS Mahony/Madgwick examples)",
                "rph": "roll pitch heading (ahrs_9dof.ino, Adafruit_Simple_AHRS)"}
DEFAULT_EULER_ORDER = "hpr"
# ENU yaw = heading + this, per order (module docstring)
_HEADING_TO_YAW_DEG = {"hpr": -90.0, "rph": 90.0}

# MotionCal's units, as calibration.ino scales them. Its g is 9.8 m/s^2, not standard gravity
# (units.STANDARD_GRAVITY_M_S2): a fact of the format, so it stays here under its own name.
MOTIONCAL_G_MPS2 = 9.8
MOTIONCAL_ACCEL_PER_MPS2 = 8192 / MOTIONCAL_G_MPS2
MOTIONCAL_GYRO_PER_DPS = 16.0
MOTIONCAL_MAG_PER_UT = 10.0
ORPHANS_TO_UNFUSE = 2  # readings in a row with no orientation between that end the fused mode
_NWU_TO_ENU = yaw_rotation(math.pi / 2)  # a north-west-up frame is ENU turned by -90 deg about up

_MILLIS_PREFIX = re.compile(rb"^\d{1,10} - ")
_SEPARATORS = re.compile(rb"\s*,\s*|\s+")


def _numbers(body: bytes, count: int) -> list[bytes] | None:
    cells = _SEPARATORS.split(body.strip())
    return cells if len(cells) == count else None


def _floats(cells: list[bytes]) -> list[float] | None:
    try:
        values = [float(c) for c in cells]
    except ValueError:
        return None
    return values if all(math.isfinite(v) for v in values) else None


def _within(v: Vector3, limit: float) -> bool:
    return all(-limit <= c <= limit for c in v)


def _sensors(values: list[float]) -> tuple[Vector3, Vector3, Vector3] | None:
    a, g, m = tuple(values[0:3]), tuple(values[3:6]), tuple(values[6:9])
    if _within(a, ACCEL_LIMIT_MPS2) and _within(g, GYRO_LIMIT_RADPS) and _within(m, MAG_LIMIT_UT):
        return a, g, m
    return None


def parse_raw(body: bytes) -> tuple[tuple[Vector3, Vector3, Vector3], bool] | None:
    """The body of a `Raw:` line -> ((accel m/s^2, gyro rad/s, mag uT), is_integer_variant), or None."""
    cells = _numbers(body, 9)
    if cells is None:
        return None
    integers = not any(b"." in c or b"e" in c.lower() for c in cells)
    values = _floats(cells)
    if values is None:
        return None
    if integers:
        scaled = [v / MOTIONCAL_ACCEL_PER_MPS2 for v in values[0:3]] + \
                 [v / MOTIONCAL_GYRO_PER_DPS * RAD_PER_DEG for v in values[3:6]] + \
                 [v / MOTIONCAL_MAG_PER_UT for v in values[6:9]]
    else:
        scaled = values[0:3] + [v * RAD_PER_DEG for v in values[3:6]] + values[6:9]
    sensors = _sensors(scaled)
    return None if sensors is None else (sensors, integers)


def parse_uni(body: bytes) -> tuple[Vector3, Vector3, Vector3] | None:
    """The body of a `Uni:` line (SI) -> (accel m/s^2, gyro rad/s, mag uT), or None."""
    cells = _numbers(body, 9)
    values = None if cells is None else _floats(cells)
    return None if values is None else _sensors(values)


def parse_orientation(body: bytes, euler_order: str = DEFAULT_EULER_ORDER) -> Quaternion | None:
    """The body of an `Orientation:` line (three angles in degrees, in `euler_order`) -> the ENU
    quaternion, or None."""
    cells = _numbers(body, 3)
    values = None if cells is None else _floats(cells)
    if values is None or not all(-720.0 <= v <= 720.0 for v in values):
        return None
    if euler_order == "hpr":
        heading, pitch, roll = values
    else:
        roll, pitch, heading = values
    if not -90.0 <= pitch <= 90.0:
        return None
    return from_euler_deg(roll, pitch, heading + _HEADING_TO_YAW_DEG[euler_order])


def parse_quaternion(body: bytes) -> Quaternion | None:
    """The body of a `Quaternion:` line (w, x, y, z of the sketch's north-west-up frame) -> the ENU
    quaternion (normalized), or None."""
    cells = _numbers(body, 4)
    values = None if cells is None else _floats(cells)
    if values is None:
        return None
    norm = math.sqrt(sum(v * v for v in values))
    if not QUAT_NORM_MIN <= norm <= QUAT_NORM_MAX:
        return None
    try:
        return normalize(multiply(_NWU_TO_ENU, tuple(values)))
    except QuaternionError:
        return None


def is_sketch_line(line: bytes, euler_order: str = DEFAULT_EULER_ORDER) -> bool:
    """Whether this is a valid sketch line that carries a reading or an orientation (detection)."""
    line = _MILLIS_PREFIX.sub(b"", line.strip(), count=1)
    if line.startswith(b"Raw:"):
        return parse_raw(line[4:]) is not None
    if line.startswith(b"Uni:"):
        return parse_uni(line[4:]) is not None
    if line.startswith(b"Orientation:"):
        return parse_orientation(line[12:], euler_order) is not None
    if line.startswith(b"Quaternion:"):
        return parse_quaternion(line[11:]) is not None
    return False


class SketchLineDecoder:
    """Sans-I/O: `feed(bytes, t_s) -> [ImuSample]`, never raises."""

    def __init__(self, euler_order: str = DEFAULT_EULER_ORDER) -> None:
        if euler_order not in EULER_ORDERS:
            raise ValueError(f"unknown Euler order {euler_order!r}; one of {', '.join(EULER_ORDERS)}")
        self.euler_order = euler_order
        self.splitter = LineSplitter(MAX_LINE_BYTES)
        self.fused = False  # the board sends orientation (module docstring)
        self.lines_ok = 0  # lines that gave a sample
        self._malformed = 0
        self.lines_unknown = 0  # no sketch line (banners, sensor details, noise)
        self.lines_unused = 0  # valid, but carrying nothing new (Cal1/Cal2, Took, a reading sent twice)
        self.calibration_lines: dict[str, str] = {}  # "Cal1" / "Cal2" -> the latest such line's values
        self._uni_seen = False
        self._quaternion_seen = False
        self._reading: tuple[Vector3, Vector3, Vector3] | None = None  # the latest, for a fused sample
        self._orphans = 0  # readings in a row that came while one was still held (no orientation between)

    @property
    def lines_rejected(self) -> int:
        """Sketch lines whose values fail the checks, and over-long lines."""
        return self._malformed + self.splitter.too_long

    def stats(self) -> dict[str, int]:
        return {"lines_ok": self.lines_ok, "lines_rejected": self.lines_rejected,
                "lines_unknown": self.lines_unknown, "lines_unused": self.lines_unused,
                "lines_too_long": self.splitter.too_long}

    def feed(self, data: bytes, t_s: float = 0.0) -> list[ImuSample]:
        out: list[ImuSample] = []
        for line in self.splitter.feed(data):
            sample = self._line(_MILLIS_PREFIX.sub(b"", line.strip(), count=1), t_s)
            if sample is not None:
                self.lines_ok += 1
                out.append(sample)
        return out

    def _line(self, line: bytes, t_s: float) -> ImuSample | None:
        if not line:
            return None
        if line.startswith(b"Raw:"):
            parsed = parse_raw(line[4:])
            if parsed is None:
                return self._bad()
            reading, integers = parsed
            if integers and self._uni_seen:
                self.lines_unused += 1
                return None
            return self._reading_sample(reading, t_s)
        if line.startswith(b"Uni:"):
            reading = parse_uni(line[4:])
            if reading is None:
                return self._bad()
            self._uni_seen = True
            return self._reading_sample(reading, t_s)
        if line.startswith(b"Quaternion:"):
            q = parse_quaternion(line[11:])
            if q is None:
                return self._bad()
            self._quaternion_seen = True
            return self._fused_sample(q, t_s)
        if line.startswith(b"Orientation:"):
            q = parse_orientation(line[12:], self.euler_order)
            if q is None:
                return self._bad()
            if self._quaternion_seen:
                self.lines_unused += 1
                return None
            return self._fused_sample(q, t_s)
        if line.startswith((b"Cal1:", b"Cal2:")):
            self.calibration_lines[line[:4].decode()] = line[5:].decode("ascii", "replace").strip()[:200]
            self.lines_unused += 1
            return None
        if line.startswith(b"Took "):
            self.lines_unused += 1
            return None
        self.lines_unknown += 1
        return None

    def _bad(self) -> None:
        self._malformed += 1
        return None

    def _reading_sample(self, reading, t_s: float) -> ImuSample | None:
        if self.fused:  # held for the next orientation, which carries it
            self._orphans = self._orphans + 1 if self._reading is not None else 0
            self._reading = reading
            if self._orphans < ORPHANS_TO_UNFUSE:
                return None
            self.fused, self._reading = False, None  # orientation stopped coming (reflashed): raw again
        a, g, m = reading
        return ImuSample(t_s=t_s, accel_mps2=a, gyro_radps=g, mag_uT=m)

    def _fused_sample(self, q: Quaternion, t_s: float) -> ImuSample:
        self.fused = True
        self._orphans = 0
        reading, self._reading = self._reading, None
        if reading is None:
            return ImuSample(t_s=t_s, quat=q)
        a, g, m = reading
        return ImuSample(t_s=t_s, accel_mps2=a, gyro_radps=g, mag_uT=m, quat=q)
