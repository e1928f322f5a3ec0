"""Deterministic synthetic 9-DOF IMU with ground-truth orientation.

Stands in for the Adafruit 9-DOF board (LSM303DLHC accelerometer + magnetometer,
L3GD20H gyro) in the demo, the tests and the benchmarks.

Motion model
------------
The ground truth is a sequence of *segments*, each a whole number of samples:

- rest: the orientation is constant, the angular velocity is exactly zero;
- move: a minimum-jerk rotation by angle theta about a fixed body-frame unit axis u,
  lasting T seconds, starting at q0:

      s(tau)  = 10 tau^3 - 15 tau^4 + 6 tau^5          (tau = t / T in [0, 1))
      q(t)    = q0 (x) exp(u theta s(tau) / 2)
      w_body  = u theta s'(tau) / T                    (exact: q_dot = 0.5 q (x) (0, w_body))

  s' and s'' vanish at both ends, so moves blend smoothly into rests. T is long enough
  that the peak rate (1.875 theta / T) stays below `MAX_MOVE_RATE_DPS`.

Scenarios (`SCENARIOS`):

- ``rest``: still forever at the start orientation.
- ``motion``: rest 2-4 s, then excursions of 1-3 moves (20-180 deg about random axes,
  0.5-2 s each, each followed by a 2-4 s rest), and then a move back to the start
  orientation followed by a rest ("moved, then put back", the thesis scenario). The
  first return is complete within ~25 s.
- ``bumps``: the same rotations as ``motion`` for the same seed, plus linear-acceleration
  bumps in the world frame, independent of the rotation schedule (so they also hit rest
  phases): every 1-4 s a 0.1-0.5 s "push and stop" pulse, peak 2-6 m/s^2 in a random
  direction. The pulse a(tau) = A (3 sqrt 3 / 2) sin^2(pi tau) cos(pi tau) is smooth and has
  zero net velocity change (the board is shoved and stops again).
- ``still``: ``rest``'s motion with the noise of a real sensor lying still for a noise report:
  white noise as ``rest``, plus each gyro and accelerometer axis drifting with bias instability
  (flicker) and a random walk of known sizes (`SensorModel.still`, unless ``sensors`` is given).
- ``vibration``: ``rest``'s orientation on a table a motor shakes: a vertical acceleration of
  `VIBRATION_ACCEL_MPS2` and a rocking of `VIBRATION_GYRO_RADPS` (so small an angle that the true
  orientation stays the rest's), both sinusoids at `VIBRATION_HZ`: a peak in the live spectrum.
- ``calibrate``: what a person does for a full calibration, on a loop (~90 s): still and flat
  for 8 s (the gyro step), then each other face up in turn (-z, +x, -x, +y, -y) held 3 s,
  flat again for 3 s (+z), then a magnetometer sweep: ten 360 deg spins about the board's z
  axis, each after a tilt that puts the field at the centre latitude of one band of the
  100-region coverage partition (`CALIBRATE_SWEEP_LATITUDES_DEG`), then back to flat. The
  faces carry the start's seeded heading. With ``mag_calibrated=False`` the sweep has hard and
  soft iron to find.

The start orientation (all scenarios) is "flat-ish": a seeded random heading (0-360 deg)
and a seeded tilt of 0-10 deg about a random horizontal axis. See `Simulator.start_quat`.

Sensor model (`SensorModel`; figures from the LSM303DLHC and L3GD20H datasheets, 2013)
-------------------------------------------------------------------------------------
- accelerometer: specific force in the sensor frame f = R(q)^T (a_lin_world + (0, 0, g)),
  plus a constant seeded offset per axis, white noise, 1 mg/LSB quantization (+-2 g scale,
  12-bit left-justified output), saturation at +-2 g.
- gyro: body angular velocity plus a constant seeded zero-rate offset per axis, white noise
  of density 0.011 dps/sqrt(Hz) (rms = density sqrt(rate / 2)), 8.75 mdps/digit, +-245 dps.
- magnetometer: R(q)^T m_world with |m| = 50 uT (0.5 gauss) at 60 deg inclination
  (ENU: m_world = B (cos I sin D, cos I cos D, -sin I)), white noise, 1100 LSB/gauss on
  x and y and 980 LSB/gauss on z (+-1.3 gauss scale), saturation at +-1.3 gauss. It updates at
  its own output data rate (75 Hz by default) and holds its value in between.
  Uncalibrated (``mag_calibrated=False``): m = S m_sensor + h with a seeded hard-iron offset
  h (20-60 uT) and a mild symmetric soft-iron matrix S (I plus up to +-0.05 per element).
- bias drift (gyro and accelerometer; zero unless set, as in `SensorModel.still`): bias
  instability B (IEEE Std 952 flicker: one-sided PSD B^2 / (2 pi f), a flat Allan deviation of
  0.664 B) made of Gauss-Markov processes two per decade of correlation time, 0.1 s to 2.8 h, of
  equal variance B^2 ln(sqrt(10)) / pi each (their sum has that 1/f PSD over the band); and a
  random walk K (per sqrt(s); Allan deviation K sqrt(tau / 3)). From a fifth noise stream, drawn
  only when a drift is set: the other scenarios' numbers do not change.

Each sensor value is a whole number of its LSB (what the device registers hold), expressed
in SI: m/s^2, rad/s, uT. Quaternions are (w, x, y, z), rotating sensor-frame vectors into
the ENU world frame: v_world = q v_sensor q*.

Determinism
-----------
Everything comes from `numpy.random.SeedSequence(seed)`, spawned into independent PCG64
streams: device constants (offsets, iron, start orientation), rotation plan, bumps, sensor
noise, and bias drift (the fifth, used only when a drift is set). The stream of chunks is a fixed function of (scenario, rate, seed, sensors,
mag_calibrated); ``duration_s`` only truncates it, and `samples()` / `simulate()` are built
on `chunks()`, so all three agree bit for bit. Generation is lazy (one chunk per segment,
at most 4 s), so an endless stream runs in bounded memory.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, fields

import numpy as np

from gateway.quaternion_np import conjugate as quat_conjugate
from gateway.quaternion_np import from_axis_angle as _quat_from_axis_angle
from gateway.quaternion_np import multiply as quat_multiply
from gateway.quaternion_np import rotate as quat_rotate
from gateway.quaternion_np import rotate_inverse as quat_rotate_inverse
from gateway.sample import ImuSample
from gateway.units import STANDARD_GRAVITY_M_S2, UT_PER_GAUSS

__all__ = [
    "G_MPS2",
    "SCENARIOS",
    "SensorModel",
    "SimChunk",
    "Simulator",
    "simulate",
    "quat_multiply",
    "quat_rotate",
    "quat_rotate_inverse",
]

G_MPS2 = STANDARD_GRAVITY_M_S2  # 1 g (the name other modules import from here)
SCENARIOS = ("rest", "motion", "bumps", "calibrate", "still", "vibration")

# The vibration scenario: a motor on the table, at one frequency (below Nyquist from 75 Hz on)
VIBRATION_HZ = 37.0
VIBRATION_ACCEL_MPS2 = 0.5  # amplitude of the table's vertical shaking, world frame
VIBRATION_GYRO_RADPS = (0.02, 0.01, 0.0)  # amplitude of the rocking it brings, sensor frame

# The calibrate scenario: holds (s) and the sweep's field latitudes (deg, relative to the board's z
# axis: the centres of the ten bands of gateway/calibration/mag_ellipsoid.SphereRegions(100)).
CALIBRATE_FLAT_S = 8.0
CALIBRATE_FACE_S = 3.0
CALIBRATE_FACES = ("-z", "+x", "-x", "+y", "-y")
CALIBRATE_SWEEP_LATITUDES_DEG = (-81.9, -66.9, -48.6, -29.3, -9.8, 9.8, 29.3, 48.6, 66.9, 81.9)

# Rotation plan (motion and bumps scenarios).
REST_S = (2.0, 4.0)  # rest phase duration range, s
MOVE_S = (0.5, 2.0)  # move duration range, s
MOVE_ANGLE_DEG = (20.0, 180.0)  # move angle range (random axis), deg
MOVES_PER_EXCURSION = (1, 3)  # moves away from the start before returning to it
MAX_MOVE_RATE_DPS = 180.0  # moves are slow enough for the gyro's +-245 dps scale
START_TILT_MAX_DEG = 10.0

# Linear-acceleration bumps (bumps scenario), world frame.
BUMP_GAP_S = (1.0, 4.0)  # from the end of one bump to the start of the next
BUMP_S = (0.1, 0.5)
BUMP_PEAK_MPS2 = (2.0, 6.0)

_FACE_UP = {  # (w, x, y, z): the board turned so that this axis points up (then the start's heading)
    "-z": np.array([0.0, 1.0, 0.0, 0.0]),
    "+x": np.array([math.cos(math.pi / 4), 0.0, -math.sin(math.pi / 4), 0.0]),
    "-x": np.array([math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0]),
    "+y": np.array([math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0]),
    "-y": np.array([math.cos(math.pi / 4), -math.sin(math.pi / 4), 0.0, 0.0]),
}
_MIN_JERK_PEAK_RATE = 1.875  # max of s'(tau), at tau = 0.5
_BUMP_SHAPE_NORM = 3.0 * math.sqrt(3.0) / 4.0  # 1 / max of 2 sin^2(pi t) cos(pi t)


# --------------------------------------------------------------------------- quaternions
# (w, x, y, z) arrays of shape (..., 4); vectors (..., 3); all broadcast: gateway/quaternion_np.py.
# The names quat_multiply, quat_rotate, quat_rotate_inverse stay importable from here.


def _normalized(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _random_unit_vector(rng: np.random.Generator) -> np.ndarray:
    while True:
        v = rng.standard_normal(3)
        n = float(np.linalg.norm(v))
        if n > 1e-6:
            return v / n


def _min_jerk(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-jerk profile s(tau) and ds/dtau on [0, 1]."""
    tau2 = tau * tau
    s = tau2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
    ds = 30.0 * tau2 * (1.0 - tau) ** 2
    return s, ds


# --------------------------------------------------------------------------- sensor model


@dataclass(frozen=True)
class SensorModel:
    """Sensor figures, SI units. Defaults follow the datasheets (2013 editions) at the
    scales the firmware uses (accel +-2 g, gyro +-245 dps, mag +-1.3 gauss).

    A LSB of 0 disables quantization of that sensor, an infinite range disables clipping.
    """

    # LSM303DLHC accelerometer, FS = +-2 g: sensitivity 1 mg/LSB (12-bit, left-justified).
    accel_lsb_mps2: float = 1e-3 * G_MPS2
    # White noise, rms per axis: ~3 mg (project figure; the datasheet's 220 ug/sqrt(Hz)
    # density gives ~1.6 mg at 100 Hz, real boards are noisier).
    accel_noise_mps2: float = 3e-3 * G_MPS2
    # Zero-g offset, seeded uniform in +-this per axis: 20 mg (datasheet typ. +-60 mg;
    # boards measured for the project show ~10 mg).
    accel_offset_max_mps2: float = 20e-3 * G_MPS2
    # Full scale +-2 g: readings saturate here.
    accel_range_mps2: float = 2.0 * G_MPS2

    # L3GD20H gyro, FS = +-245 dps: sensitivity 8.75 mdps/digit.
    gyro_lsb_radps: float = math.radians(8.75e-3)
    # Rate noise density 0.011 dps/sqrt(Hz); rms = density * sqrt(rate / 2).
    gyro_noise_density_radps_rthz: float = math.radians(0.011)
    # Zero-rate level, seeded uniform in +-this per axis: 3 dps (datasheet typ. +-10 dps at
    # 245 dps; the project's boards show ~2.5 dps).
    gyro_offset_max_radps: float = math.radians(3.0)
    # Full scale +-245 dps.
    gyro_range_radps: float = math.radians(245.0)

    # Earth field (declination 0, inclination 60 deg, 0.5 gauss: mid-latitude Europe).
    mag_field_uT: float = 50.0
    mag_inclination_deg: float = 60.0  # positive: field points below the horizon
    mag_declination_deg: float = 0.0  # positive: magnetic north east of true north
    # LSM303DLHC magnetometer, +-1.3 gauss: 1100 LSB/gauss (x, y), 980 LSB/gauss (z).
    mag_lsb_xy_uT: float = UT_PER_GAUSS / 1100.0
    mag_lsb_z_uT: float = UT_PER_GAUSS / 980.0
    # White noise, rms per axis (~3 LSB; the datasheet gives no noise figure).
    mag_noise_uT: float = 0.3
    # Full scale +-1.3 gauss.
    mag_range_uT: float = 1.3 * UT_PER_GAUSS
    # Output data rate (datasheet choices 0.75 ... 75, 220 Hz); between updates the last
    # reading is held. None: a new reading every sample.
    mag_rate_hz: float | None = 75.0
    # Bias drift (0: none). Bias instability B (IEEE 952 flicker coefficient) and random walk K.
    gyro_bias_instability_radps: float = 0.0
    gyro_rate_random_walk_radps_rts: float = 0.0  # rad/s per sqrt(s)
    accel_bias_instability_mps2: float = 0.0
    accel_random_walk_mps2_rts: float = 0.0  # m/s^2 per sqrt(s)

    # Uncalibrated magnetometer only (Simulator(mag_calibrated=False)):
    # hard-iron offset, seeded random direction, magnitude uniform in [max/3, max].
    mag_hard_iron_max_uT: float = 60.0
    # soft-iron matrix I + E, E symmetric, elements seeded uniform in +-this.
    mag_soft_iron_max: float = 0.05

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None and f.name == "mag_rate_hz":
                continue
            if not isinstance(value, (int, float)) or math.isnan(value) or value < 0:
                raise ValueError(f"SensorModel.{f.name} must be a number >= 0, got {value!r}")
        if self.mag_rate_hz is not None and self.mag_rate_hz <= 0:
            raise ValueError("SensorModel.mag_rate_hz must be > 0 or None")

    @classmethod
    def ideal(cls) -> SensorModel:
        """No noise, no offsets, no quantization, no saturation, a new mag reading every
        sample: the sensors report the ground truth exactly (iron effects still apply
        when the magnetometer is uncalibrated)."""
        inf = math.inf
        return cls(
            accel_lsb_mps2=0.0,
            accel_noise_mps2=0.0,
            accel_offset_max_mps2=0.0,
            accel_range_mps2=inf,
            gyro_lsb_radps=0.0,
            gyro_noise_density_radps_rthz=0.0,
            gyro_offset_max_radps=0.0,
            gyro_range_radps=inf,
            mag_lsb_xy_uT=0.0,
            mag_lsb_z_uT=0.0,
            mag_noise_uT=0.0,
            mag_range_uT=inf,
            mag_rate_hz=None,
        )

    @classmethod
    def still(cls) -> SensorModel:
        """The ``still`` scenario's sensors: the datasheet white noise plus bias drift of known
        sizes, with the bias instability plateau between the white noise and the random walk
        on the Allan deviation: gyro 0.005 dps (18 deg/h) bias instability and 4e-4 dps/sqrt(s)
        rate random walk; accelerometer 100 ug and 8 ug/sqrt(s)."""
        return cls(
            gyro_bias_instability_radps=math.radians(0.005),
            gyro_rate_random_walk_radps_rts=math.radians(4e-4),
            accel_bias_instability_mps2=100e-6 * G_MPS2,
            accel_random_walk_mps2_rts=8e-6 * G_MPS2,
        )

    @property
    def has_drift(self) -> bool:
        return any((self.gyro_bias_instability_radps, self.gyro_rate_random_walk_radps_rts,
                    self.accel_bias_instability_mps2, self.accel_random_walk_mps2_rts))

    def gyro_noise_rms_radps(self, rate_hz: float) -> float:
        """Per-axis gyro noise rms at an output rate (bandwidth = Nyquist)."""
        return self.gyro_noise_density_radps_rthz * math.sqrt(rate_hz / 2.0)

    def mag_field_world_uT(self) -> np.ndarray:
        """Earth field in ENU, uT."""
        inc = math.radians(self.mag_inclination_deg)
        dec = math.radians(self.mag_declination_deg)
        b = self.mag_field_uT
        return np.array(
            [b * math.cos(inc) * math.sin(dec), b * math.cos(inc) * math.cos(dec), -b * math.sin(inc)]
        )


def _quantize(v: np.ndarray, lsb: np.ndarray | float, full_scale: float) -> np.ndarray:
    """Round to whole LSBs (where lsb > 0) and saturate at the largest count within
    +-full_scale."""
    lsb = np.broadcast_to(np.asarray(lsb, dtype=float), v.shape[-1:])
    if not np.any(lsb > 0):
        return np.clip(v, -full_scale, full_scale)
    safe = np.where(lsb > 0, lsb, 1.0)
    limit = np.floor(full_scale / safe)  # counts; inf stays inf
    counts = np.clip(np.round(v / safe), -limit, limit)
    return np.where(lsb > 0, counts * safe, np.clip(v, -full_scale, full_scale))


# --------------------------------------------------------------------------- output types


@dataclass(frozen=True)
class SimChunk:
    """A block of N consecutive samples (numpy arrays, N rows)."""

    t_s: np.ndarray  # (N,) seconds, = seq / rate_hz
    accel_mps2: np.ndarray  # (N, 3) sensor frame, as measured
    gyro_radps: np.ndarray  # (N, 3) sensor frame, as measured
    mag_uT: np.ndarray  # (N, 3) sensor frame, as measured (held between mag updates)
    quat_true: np.ndarray  # (N, 4) ground truth, w x y z, sensor -> ENU world
    at_rest: np.ndarray  # (N,) bool: no rotation and no linear acceleration
    lin_accel_mps2: np.ndarray  # (N, 3) true linear acceleration, world frame
    mag_new: np.ndarray  # (N,) bool: the magnetometer produced a new reading at this sample
    seq0: int = 0  # sequence number of the first row

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @classmethod
    def concatenate(cls, chunks: list[SimChunk]) -> SimChunk:
        if not chunks:
            return cls._empty()
        names = [f.name for f in fields(cls) if f.name != "seq0"]
        return cls(**{n: np.concatenate([getattr(c, n) for c in chunks]) for n in names}, seq0=chunks[0].seq0)

    @classmethod
    def _empty(cls) -> SimChunk:
        z3 = np.zeros((0, 3))
        return cls(np.zeros(0), z3, z3.copy(), z3.copy(), np.zeros((0, 4)), np.zeros(0, bool), z3.copy(), np.zeros(0, bool))


@dataclass(frozen=True)
class _Segment:
    n: int  # samples
    q0: np.ndarray  # (4,) orientation at the start
    axis: np.ndarray  # (3,) body-frame unit axis (moves)
    angle_rad: float  # 0 for a rest

    @property
    def moving(self) -> bool:
        return self.angle_rad != 0.0

    def q_end(self) -> np.ndarray:
        if not self.moving:
            return self.q0
        return _normalized(quat_multiply(self.q0, _quat_from_axis_angle(self.axis, self.angle_rad)))


# --------------------------------------------------------------------------- simulator


class Simulator:
    """Seeded synthetic IMU. See the module docstring for the model."""

    def __init__(
        self,
        scenario: str = "motion",
        rate_hz: float = 100.0,
        seed: int = 1,
        sensors: SensorModel | None = None,
        mag_calibrated: bool = True,
    ) -> None:
        if scenario not in SCENARIOS:
            raise ValueError(f"unknown scenario {scenario!r}; valid scenarios: {', '.join(SCENARIOS)}")
        if isinstance(rate_hz, bool) or not isinstance(rate_hz, (int, float)) or not (0 < rate_hz < math.inf):
            raise ValueError(f"rate_hz must be a finite number > 0, got {rate_hz!r}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
        self.scenario = scenario
        self.rate_hz = float(rate_hz)
        self.seed = int(seed)
        if sensors is None:
            sensors = SensorModel.still() if scenario == "still" else SensorModel()
        self.sensors = sensors
        self.mag_calibrated = bool(mag_calibrated)
        self._draw_device_constants()

    # ---- seeded constants

    def _streams(self) -> list[np.random.Generator]:
        """Fresh generators: [device constants, plan, bumps, noise, bias drift]. (SeedSequence's
        children are fixed by their index: the first four are those of the four-stream model.)"""
        return [np.random.Generator(np.random.PCG64(s)) for s in np.random.SeedSequence(self.seed).spawn(5)]

    def _draw_device_constants(self) -> None:
        rng = self._streams()[0]
        s = self.sensors
        self._gyro_offset = rng.uniform(-1.0, 1.0, 3) * s.gyro_offset_max_radps
        self._accel_offset = rng.uniform(-1.0, 1.0, 3) * s.accel_offset_max_mps2
        hard = _random_unit_vector(rng) * rng.uniform(1.0 / 3.0, 1.0) * s.mag_hard_iron_max_uT
        e = rng.uniform(-1.0, 1.0, (3, 3)) * s.mag_soft_iron_max
        soft = np.eye(3) + 0.5 * (e + e.T)
        heading = rng.uniform(0.0, 2.0 * math.pi)
        tilt = rng.uniform(0.0, math.radians(START_TILT_MAX_DEG))
        tilt_dir = rng.uniform(0.0, 2.0 * math.pi)
        q_yaw = _quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), heading)
        q_tilt = _quat_from_axis_angle(np.array([math.cos(tilt_dir), math.sin(tilt_dir), 0.0]), tilt)
        self._start_quat = _normalized(quat_multiply(q_tilt, q_yaw))
        if self.mag_calibrated:
            hard, soft = np.zeros(3), np.eye(3)
        self._hard_iron = hard
        self._soft_iron = soft
        self._mag_world = s.mag_field_world_uT()

    @property
    def gyro_offset_radps(self) -> np.ndarray:
        """True zero-rate offset added to every gyro reading, rad/s (3,)."""
        return self._gyro_offset.copy()

    @property
    def accel_offset_mps2(self) -> np.ndarray:
        """True offset added to every accelerometer reading, m/s^2 (3,)."""
        return self._accel_offset.copy()

    @property
    def mag_hard_iron_uT(self) -> np.ndarray:
        """Hard-iron offset h in m = S m_sensor + h, uT (zeros when calibrated)."""
        return self._hard_iron.copy()

    @property
    def mag_soft_iron(self) -> np.ndarray:
        """Soft-iron matrix S in m = S m_sensor + h (identity when calibrated)."""
        return self._soft_iron.copy()

    @property
    def mag_field_world_uT(self) -> np.ndarray:
        """Earth field in the ENU world frame, uT."""
        return self._mag_world.copy()

    @property
    def start_quat(self) -> np.ndarray:
        """Orientation at t = 0 (w, x, y, z): seeded heading, tilt <= 10 deg."""
        return self._start_quat.copy()

    # ---- rotation plan

    def _n(self, seconds: float) -> int:
        return max(2, int(round(seconds * self.rate_hz)))

    def _rest(self, rng: np.random.Generator, q: np.ndarray) -> _Segment:
        return _Segment(self._n(rng.uniform(*REST_S)), q, np.zeros(3), 0.0)

    def _move(self, rng: np.random.Generator, q: np.ndarray, axis: np.ndarray, angle: float) -> _Segment:
        t_min = max(MOVE_S[0], _MIN_JERK_PEAK_RATE * angle / math.radians(MAX_MOVE_RATE_DPS))
        duration = rng.uniform(t_min, max(t_min, MOVE_S[1]))
        return _Segment(self._n(duration), q, axis, angle)

    def _return_move(self, rng: np.random.Generator, q: np.ndarray, target: np.ndarray) -> _Segment:
        # body-frame rotation q_rel with q (x) q_rel = target, shortest way round
        q_rel = quat_multiply(quat_conjugate(q), target)
        if q_rel[0] < 0:
            q_rel = -q_rel
        sin_half = float(np.linalg.norm(q_rel[1:]))
        angle = 2.0 * math.atan2(sin_half, float(q_rel[0]))
        axis = q_rel[1:] / sin_half if sin_half > 1e-12 else np.array([0.0, 0.0, 1.0])
        return self._move(rng, q, axis, angle)

    def _plan(self, rng: np.random.Generator) -> Iterator[_Segment]:
        q_start = self._start_quat
        if self.scenario in ("rest", "still", "vibration"):
            while True:
                yield _Segment(max(1, int(round(self.rate_hz))), q_start, np.zeros(3), 0.0)
        if self.scenario == "calibrate":
            yield from self._calibrate_plan(rng)
        q = q_start
        yield self._rest(rng, q)
        while True:
            for _ in range(int(rng.integers(MOVES_PER_EXCURSION[0], MOVES_PER_EXCURSION[1] + 1))):
                axis = _random_unit_vector(rng)
                angle = math.radians(rng.uniform(*MOVE_ANGLE_DEG))
                seg = self._move(rng, q, axis, angle)
                yield seg
                q = seg.q_end()
                yield self._rest(rng, q)
            seg = self._return_move(rng, q, q_start)
            if seg.angle_rad > 0.0:
                yield seg
            q = q_start  # exactly, so returns never accumulate round-off
            yield self._rest(rng, q)

    def _calibrate_plan(self, rng: np.random.Generator) -> Iterator[_Segment]:
        """The calibrate scenario (see the module docstring), forever."""
        q_start = self._start_quat
        z = np.array([0.0, 0.0, 1.0])
        x_world = quat_rotate(q_start, np.array([1.0, 0.0, 0.0]))
        q_heading = _quat_from_axis_angle(z, math.atan2(float(x_world[1]), float(x_world[0])))  # no tilt
        while True:
            q = q_start
            yield _Segment(self._n(CALIBRATE_FLAT_S), q, np.zeros(3), 0.0)
            for face in CALIBRATE_FACES + ("+z",):
                target = q_start if face == "+z" else _normalized(quat_multiply(q_heading, _FACE_UP[face]))
                seg = self._return_move(rng, q, target)
                yield seg
                q = target
                yield _Segment(self._n(CALIBRATE_FACE_S), q, np.zeros(3), 0.0)
            for lat_deg in CALIBRATE_SWEEP_LATITUDES_DEG:
                m = quat_rotate_inverse(q, self._mag_world)  # the field in the board frame
                m = m / np.linalg.norm(m)
                lat = math.asin(max(-1.0, min(1.0, float(m[2]))))
                u = np.cross(z, m)  # turning the board about z x m by +a raises the field's latitude by a
                delta = math.radians(lat_deg) - lat
                if np.linalg.norm(u) > 1e-9 and abs(delta) > 1e-6:
                    u = u / np.linalg.norm(u) * (1.0 if delta > 0 else -1.0)
                    seg = self._move(rng, q, u, abs(delta))
                    yield seg
                    q = seg.q_end()
                seg = self._move(rng, q, z, 2.0 * math.pi)
                yield seg
                q = seg.q_end()
            seg = self._return_move(rng, q, q_start)
            if seg.angle_rad > 0.0:
                yield seg

    def _segment_truth(self, seg: _Segment) -> tuple[np.ndarray, np.ndarray]:
        """Ground-truth quaternions (n, 4) and body angular velocity (n, 3) of a segment."""
        if not seg.moving:
            return np.tile(seg.q0, (seg.n, 1)), np.zeros((seg.n, 3))
        tau = np.arange(seg.n) / seg.n
        s, ds = _min_jerk(tau)
        quat = quat_multiply(seg.q0, _quat_from_axis_angle(seg.axis, seg.angle_rad * s))
        omega = seg.axis * (seg.angle_rad * ds * (self.rate_hz / seg.n))[:, None]
        return quat, omega

    # ---- sensors

    def _measure(
        self,
        seq0: int,
        quat: np.ndarray,
        omega: np.ndarray,
        lin: np.ndarray,
        noise: np.ndarray,
        mag_hold: list[np.ndarray],
        drift: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        s = self.sensors
        n = quat.shape[0]
        f_world = lin + np.array([0.0, 0.0, G_MPS2])
        accel = quat_rotate_inverse(quat, f_world) + self._accel_offset + noise[:, 0:3] * s.accel_noise_mps2
        if drift is not None:
            accel = accel + drift[:, 3:6]
        accel = _quantize(accel, s.accel_lsb_mps2, s.accel_range_mps2)

        gyro = omega + self._gyro_offset + noise[:, 3:6] * s.gyro_noise_rms_radps(self.rate_hz)
        if drift is not None:
            gyro = gyro + drift[:, 0:3]
        gyro = _quantize(gyro, s.gyro_lsb_radps, s.gyro_range_radps)

        mag = quat_rotate_inverse(quat, self._mag_world)
        if not self.mag_calibrated:
            mag = mag @ self._soft_iron.T + self._hard_iron
        mag = mag + noise[:, 6:9] * s.mag_noise_uT
        mag = _quantize(mag, np.array([s.mag_lsb_xy_uT, s.mag_lsb_xy_uT, s.mag_lsb_z_uT]), s.mag_range_uT)

        new = self._mag_updates(seq0, n)
        # sample-and-hold: each row takes the latest new reading (or the one carried over)
        pos = np.where(new, np.arange(n), -1)
        np.maximum.accumulate(pos, out=pos)
        carried = mag_hold[0] if mag_hold else np.zeros(3)
        held = np.vstack([carried[None, :], mag])[pos + 1]
        if n:
            mag_hold[:] = [held[-1].copy()]
        return accel, gyro, held, new

    def _mag_updates(self, seq0: int, n: int) -> np.ndarray:
        """True where the magnetometer has a new reading (its ODR grid crosses a sample)."""
        rate = self.sensors.mag_rate_hz
        if rate is None or rate >= self.rate_hz:
            return np.ones(n, bool)
        idx = np.arange(seq0, seq0 + n, dtype=float)
        new = np.floor(idx * rate / self.rate_hz) != np.floor((idx - 1.0) * rate / self.rate_hz)
        new[idx == 0] = True
        return new

    # ---- public streams

    def chunks(self, duration_s: float | None = None) -> Iterator[SimChunk]:
        """Vectorized blocks of samples, one per plan segment (<= 4 s each).

        duration_s: None for an endless stream; else round(duration_s * rate_hz) samples.
        Every call starts again at t = 0 with the same numbers.
        """
        total = None if duration_s is None else _sample_count(duration_s, self.rate_hz)
        _, plan_rng, bump_rng, noise_rng, drift_rng = self._streams()
        bumps = _BumpTrain(bump_rng, self.rate_hz) if self.scenario == "bumps" else None
        drift = _BiasDrift(drift_rng, self.rate_hz, self.sensors) if self.sensors.has_drift else None
        mag_hold: list[np.ndarray] = []
        seq0 = 0
        for seg in self._plan(plan_rng):
            if total is not None and seq0 >= total:
                return
            quat, omega = self._segment_truth(seg)
            n = seg.n
            lin = bumps.accel(seq0, seq0 + n) if bumps is not None else np.zeros((n, 3))
            if self.scenario == "vibration":
                lin, omega = self._vibration(seq0, n, lin, omega)
            noise = noise_rng.standard_normal((n, 9))
            accel, gyro, mag, new = self._measure(seq0, quat, omega, lin, noise, mag_hold,
                                                  drift.next(seq0, n) if drift is not None else None)
            at_rest = np.full(n, not seg.moving and self.scenario != "vibration") & ~np.any(lin != 0.0, axis=1)
            chunk = SimChunk(
                t_s=np.arange(seq0, seq0 + n) / self.rate_hz,
                accel_mps2=accel,
                gyro_radps=gyro,
                mag_uT=mag,
                quat_true=quat,
                at_rest=at_rest,
                lin_accel_mps2=lin,
                mag_new=new,
                seq0=seq0,
            )
            if total is not None and seq0 + n > total:
                chunk = _head(chunk, total - seq0)
            yield chunk
            seq0 += n

    def _vibration(self, seq0: int, n: int, lin: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The vibration scenario's shaking added to the linear acceleration and the measured rate."""
        phase = np.sin(2.0 * math.pi * VIBRATION_HZ * np.arange(seq0, seq0 + n) / self.rate_hz)[:, None]
        lin = lin + phase * np.array([0.0, 0.0, VIBRATION_ACCEL_MPS2])
        return lin, omega + phase * np.array(VIBRATION_GYRO_RADPS)

    def samples(self, duration_s: float | None = None) -> Iterator[ImuSample]:
        """Per-sample records (seq = 0, 1, ...; t_s = seq / rate_hz). The ground truth is
        not included (quat=None): the filter must not see it."""
        for c in self.chunks(duration_s):
            for i, (t, a, g, m) in enumerate(
                zip(c.t_s.tolist(), c.accel_mps2.tolist(), c.gyro_radps.tolist(), c.mag_uT.tolist())
            ):
                yield ImuSample(t_s=t, accel_mps2=tuple(a), gyro_radps=tuple(g), mag_uT=tuple(m), seq=c.seq0 + i)

    def simulate(self, duration_s: float) -> SimChunk:
        """The first duration_s seconds as one SimChunk."""
        if duration_s is None:
            raise ValueError("simulate() needs a finite duration_s")
        return SimChunk.concatenate(list(self.chunks(duration_s)))


DRIFT_TAUS_S = tuple(10.0 ** (k / 2.0) for k in range(-2, 9))  # 0.1 s ... 2.8 h, two per decade
DRIFT_SPACING = math.sqrt(10.0)  # the ratio of neighbouring correlation times
DRIFT_GRID_HZ = 20.0  # the drift's own step rate (at most the sample rate)


class _BiasDrift:
    """Gyro (columns 0-2) and accelerometer (3-5) bias drift, chunk after chunk: bias instability
    as a sum of Gauss-Markov processes (AR(1) steps, started in their stationary state) and a
    random walk, both stepped on a grid of at most DRIFT_GRID_HZ and interpolated linearly to the
    sample times (the drift lives below a few Hz, where the white noise hides the grid anyway;
    at 400 Hz it draws 20 times fewer random numbers)."""

    def __init__(self, rng: np.random.Generator, rate_hz: float, s: SensorModel) -> None:
        self._rng = rng
        self._rate = rate_hz
        self._dt = 1.0 / min(rate_hz, DRIFT_GRID_HZ)
        b = np.array([s.gyro_bias_instability_radps] * 3 + [s.accel_bias_instability_mps2] * 3)
        self._rw_step = np.array([s.gyro_rate_random_walk_radps_rts] * 3 + [s.accel_random_walk_mps2_rts] * 3) \
            * math.sqrt(self._dt)
        sigma = b * math.sqrt(math.log(DRIFT_SPACING) / math.pi)  # each process's standard deviation
        a = np.array([math.exp(-self._dt / tau) for tau in DRIFT_TAUS_S])
        self._a = a[:, None]  # (processes, 1)
        self._gain = np.sqrt(1.0 - a * a)[:, None] * sigma[None, :]  # (processes, 6)
        self._state = rng.standard_normal((len(DRIFT_TAUS_S), 6)) * sigma
        self._walk = np.zeros(6)
        self._grid_t = np.zeros(1)  # grid points not yet passed by the samples
        self._grid_v = self._state.sum(axis=0)[None, :].copy()

    def _steps(self, m: int) -> np.ndarray:
        """The next m grid values (m, 6)."""
        w = self._rng.standard_normal((m, len(DRIFT_TAUS_S) + 1, 6))
        out = np.empty((m, 6))
        state, a, gain = self._state, self._a, self._gain
        for i in range(m):  # a few steps a chunk, every process and axis at once
            state = a * state + gain * w[i, :-1]
            out[i] = state.sum(axis=0)
        self._state = state
        walk = self._walk + np.cumsum(w[:, -1] * self._rw_step, axis=0)
        self._walk = walk[-1].copy()
        return out + walk

    def next(self, seq0: int, n: int) -> np.ndarray:
        """The drift at samples seq0 .. seq0 + n - 1 (n, 6)."""
        if n == 0:
            return np.zeros((0, 6))
        t = np.arange(seq0, seq0 + n) / self._rate
        m = int(math.ceil((t[-1] - self._grid_t[-1]) / self._dt - 1e-9))
        if m > 0:
            k0 = int(round(self._grid_t[-1] / self._dt))
            self._grid_t = np.concatenate([self._grid_t, (k0 + np.arange(1, m + 1)) * self._dt])
            self._grid_v = np.vstack([self._grid_v, self._steps(m)])
        out = np.column_stack([np.interp(t, self._grid_t, self._grid_v[:, j]) for j in range(6)])
        keep = max(0, int(np.searchsorted(self._grid_t, t[-1], side="right")) - 1)
        self._grid_t, self._grid_v = self._grid_t[keep:], self._grid_v[keep:]
        return out


class _BumpTrain:
    """Lazily scheduled world-frame linear-acceleration pulses (sample indices)."""

    def __init__(self, rng: np.random.Generator, rate_hz: float) -> None:
        self._rng = rng
        self._rate = rate_hz
        self._pending: list[tuple[int, int, np.ndarray]] = []  # (start, n, peak vector)
        self._next_start = self._gap(0)

    def _gap(self, after: int) -> int:
        return after + int(round(self._rng.uniform(*BUMP_GAP_S) * self._rate))

    def _schedule_until(self, stop: int) -> None:
        while self._next_start < stop:
            n = max(2, int(round(self._rng.uniform(*BUMP_S) * self._rate)))
            peak = _random_unit_vector(self._rng) * self._rng.uniform(*BUMP_PEAK_MPS2)
            self._pending.append((self._next_start, n, peak))
            self._next_start = self._gap(self._next_start + n)

    def accel(self, start: int, stop: int) -> np.ndarray:
        """World-frame linear acceleration for samples [start, stop), m/s^2."""
        self._schedule_until(stop)
        out = np.zeros((stop - start, 3))
        for b0, bn, peak in self._pending:
            lo, hi = max(b0, start), min(b0 + bn, stop)
            if lo >= hi:
                continue
            tau = (np.arange(lo, hi) - b0) / bn
            shape = 2.0 * _BUMP_SHAPE_NORM * np.sin(np.pi * tau) ** 2 * np.cos(np.pi * tau)
            out[lo - start : hi - start] += shape[:, None] * peak
        self._pending = [b for b in self._pending if b[0] + b[1] > stop]
        return out


def _sample_count(duration_s: float, rate_hz: float) -> int:
    if not isinstance(duration_s, (int, float)) or not (0 <= duration_s < math.inf):
        raise ValueError(f"duration_s must be a finite number >= 0 or None, got {duration_s!r}")
    return int(round(duration_s * rate_hz))


def _head(chunk: SimChunk, n: int) -> SimChunk:
    names = [f.name for f in fields(SimChunk) if f.name != "seq0"]
    return SimChunk(**{k: getattr(chunk, k)[:n] for k in names}, seq0=chunk.seq0)


def simulate(
    scenario: str = "motion",
    duration_s: float = 60.0,
    rate_hz: float = 100.0,
    seed: int = 1,
    **kw,
) -> SimChunk:
    """All of a run concatenated into one SimChunk (tests, benchmarks).
    Extra keywords go to `Simulator` (sensors=, mag_calibrated=)."""
    return Simulator(scenario, rate_hz=rate_hz, seed=seed, **kw).simulate(duration_s)
