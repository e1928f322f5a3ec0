"""Accelerometer offset and scale from a guided six-position procedure.

The user holds the board still with each axis in turn pointing up and down (+x, -x, +y, -y, +z,
-z up). `SixPositionCollector.update(sample)` detects rest (gateway/filters/rest_detector.py), tells
which axis points up (the component along it is more than 0.9 of |a|), and collects `hold_s`
(default 1 s) of samples at rest per face, the rest detector's window counting (a face held still
counts as soon as the stillness is seen); a face is done once its mean is in. Rest poses that
are not one of the missing faces (a face already done, or in between) are kept as extra poses for
the quality figures (and for the full-matrix fit when there are enough of them).

Model (per axis i):  reading_i = scale_i * true_i + offset_i   (true: specific force, m/s^2)

First guess from the six faces (axis i up gives +g on i, down gives -g):
    offset_i = (up_i + down_i) / 2,   scale_i = (up_i - down_i) / (2 g)
then a Gauss-Newton refinement of the 6 parameters so that |(a - offset) / scale| = g for every
pose: this removes the error from a face held a few degrees off vertical (cos tilt). With 9 or
more poses, `solve(full=True)` fits a symmetric 3x3 correction C and offset o instead,
true = C (reading - o) (cross-axis sensitivity, misalignment).

Quality: the residual |a_corrected| - g over every collected pose, rms and max in mg
(1 mg = standard gravity / 1000, `units`), and the largest tilt of a face from vertical. With exactly the six
faces the diagonal model fits them exactly (6 equations, 6 unknowns): the residual is 0 by
construction, and only extra still poses (any tilt) make it a real check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..filters.rest_detector import RestDetector, RestParams
from ..sample import ImuSample
from ..units import STANDARD_GRAVITY_M_S2
from .errors import CalibrationError

FACES = ("+z", "-z", "+x", "-x", "+y", "-y")  # the order the user is asked for
FACE_HINTS = {
    "+z": "board flat, components up",
    "-z": "board flat, upside down",
    "+x": "standing on its USB-jack end",
    "-x": "standing on the end opposite the USB jack",
    "+y": "standing on its right edge",
    "-y": "standing on its left edge",
}
UP_FRACTION = 0.9
MG = STANDARD_GRAVITY_M_S2 / 1000.0


def face_of(accel) -> str | None:
    """"+x".."-z" if one axis carries more than 0.9 of |a|, else None."""
    n = math.sqrt(accel[0] ** 2 + accel[1] ** 2 + accel[2] ** 2)
    if not 0.7 * STANDARD_GRAVITY_M_S2 < n < 1.3 * STANDARD_GRAVITY_M_S2:
        return None
    for i, axis in enumerate("xyz"):
        if abs(accel[i]) > UP_FRACTION * n:
            return ("+" if accel[i] > 0 else "-") + axis
    return None


@dataclass
class AccelFit:
    offset_mps2: tuple[float, float, float]
    scale: tuple[float, float, float] | None  # per-axis gain (diagonal model)
    matrix: tuple[tuple[float, float, float], ...] | None  # full correction C (true = C (a - o))
    quality: dict = field(default_factory=dict)

    def correct(self, a) -> np.ndarray:
        a = np.asarray(a, dtype=float) - np.asarray(self.offset_mps2)
        if self.matrix is not None:
            return a @ np.asarray(self.matrix).T
        return a / np.asarray(self.scale)

    def to_json(self) -> dict:
        out = {"offset_mps2": list(self.offset_mps2)}
        if self.matrix is not None:
            out["matrix"] = [list(r) for r in self.matrix]
        else:
            out["scale"] = list(self.scale)
        out["quality"] = self.quality
        return out


def solve_six_position(faces: dict[str, np.ndarray], extra: list[np.ndarray] = (), full: bool = False,
                       g: float = STANDARD_GRAVITY_M_S2) -> AccelFit:
    """Offset and scale from the mean reading of each face ("+x" .. "-z" -> (3,) m/s^2)."""
    missing = [f for f in FACES if f not in faces]
    if missing:
        raise CalibrationError(f"accelerometer: faces missing: {', '.join(missing)}")
    up = np.array([faces["+" + a] for a in "xyz"])
    down = np.array([faces["-" + a] for a in "xyz"])
    offset = np.array([(up[i, i] + down[i, i]) / 2.0 for i in range(3)])
    scale = np.array([(up[i, i] - down[i, i]) / (2.0 * g) for i in range(3)])
    if np.any(scale < 0.5) or np.any(scale > 1.5):
        raise CalibrationError(f"accelerometer: implausible scale {np.round(scale, 3).tolist()} "
                               "(faces mixed up, or the board moved)")
    poses = np.array([faces[f] for f in FACES] + [np.asarray(p, float) for p in extra])
    from scipy.optimize import least_squares

    def resid_diag(p):
        return np.linalg.norm((poses - p[:3]) / p[3:], axis=1) - g

    sol = least_squares(resid_diag, np.concatenate([offset, scale]), method="lm", xtol=1e-14, ftol=1e-14)
    offset, scale = sol.x[:3], sol.x[3:]
    matrix = None
    if full:
        if len(poses) < 9:
            raise CalibrationError(f"accelerometer: a full 3x3 fit needs at least 9 still poses, have {len(poses)}")
        iu = np.triu_indices(3)

        def unpack(p):
            c = np.zeros((3, 3))
            c[iu] = p[3:]
            return p[:3], c + np.triu(c, 1).T

        def resid_full(p):
            o, c = unpack(p)
            return np.linalg.norm((poses - o) @ c.T, axis=1) - g

        c0 = np.diag(1.0 / scale)
        sol = least_squares(resid_full, np.concatenate([offset, c0[iu]]), method="lm", xtol=1e-14, ftol=1e-14)
        offset, c = unpack(sol.x)
        matrix = tuple(tuple(float(v) for v in row) for row in c)
    fit = AccelFit(tuple(float(v) for v in offset), None if full else tuple(float(v) for v in scale), matrix)
    corrected = fit.correct(poses)
    res = (np.linalg.norm(corrected, axis=1) - g) / MG
    tilts = []
    for f in FACES:
        v = fit.correct(faces[f])
        i = "xyz".index(f[1])
        tilts.append(math.degrees(math.acos(min(1.0, abs(v[i]) / np.linalg.norm(v)))))
    fit.quality = {
        "poses": int(len(poses)),
        "residual_rms_mg": float(np.sqrt(np.mean(res ** 2))),
        "residual_max_mg": float(np.max(np.abs(res))),
        "max_face_tilt_deg": float(max(tilts)),
    }
    return fit


class SixPositionCollector:
    """Live collector for the six faces (see the module docstring). A face counts as soon as the
    board is seen still on it: the rest detector's window (`RestParams.window_s`, 1 s) is that
    stillness, and its readings are the face's first `hold_s` (no second wait after the detection)."""

    SMOOTHING_S = 0.2  # the face the board is on (`on_face`) is told from the readings over about this long
    DWELL_S = 0.3  # ... and once it has been on it this long (a face passed on the way to another is not named)

    def __init__(self, hold_s: float = 1.0, params: RestParams = RestParams(), nominal_rate_hz: float = 100.0) -> None:
        self.hold_s = hold_s
        self.detector = RestDetector(params)
        self._nominal_dt = 1.0 / nominal_rate_hz
        self._last_t: float | None = None
        self.faces: dict[str, np.ndarray] = {}
        self.extra: list[np.ndarray] = []
        self.current_face: str | None = None  # the face the board is still on (None: moving, or between faces)
        self.on_face: str | None = None  # the face the board is on now, still or not
        self._smooth: list[float] | None = None
        self._seen: tuple[str | None, float] = (None, 0.0)  # the face the readings show, and for how long
        self._acc = [0.0, 0.0, 0.0]
        self._n = 0
        self._span = 0.0
        self._pose_taken = False  # this rest period already produced a pose

    @property
    def done(self) -> bool:
        return len(self.faces) == 6

    def missing(self) -> list[str]:
        return [f for f in FACES if f not in self.faces]

    def update(self, sample: ImuSample) -> str | None:
        """Feeds a raw sample; returns the face just completed, if any."""
        a = sample.accel_mps2
        if a is None or sample.gyro_radps is None:
            return None
        dt = self._nominal_dt if self._last_t is None else max(0.0, sample.t_s - self._last_t)
        self._last_t = sample.t_s
        self._follow(a, dt)
        at_rest = self.detector.update(dt, sample.gyro_radps, a)
        face = face_of(a) if at_rest else None
        if not at_rest or face != self.current_face:
            self._restart(face if at_rest else None)
            if not at_rest:
                self._pose_taken = False
                return None
            # still since the window began: its readings are the first of this pose
            total, n, span = self.detector.accel_window()
            self._acc, self._n, self._span = list(total), n, span
        elif self._pose_taken:
            return None
        else:
            self._acc[0] += a[0]
            self._acc[1] += a[1]
            self._acc[2] += a[2]
            self._n += 1
            self._span += dt
        if self._pose_taken or self._span + 1e-9 < self.hold_s:
            return None
        mean = np.array(self._acc) / self._n
        self._pose_taken = True
        if face is not None and face not in self.faces:
            self.faces[face] = mean
            return face
        self.extra.append(mean)
        return None

    def _follow(self, a, dt: float) -> None:
        """The face the board is on now, from the readings smoothed over SMOOTHING_S (moving or not)."""
        if self._smooth is None:
            self._smooth = [float(v) for v in a]
        else:
            k = min(1.0, dt / self.SMOOTHING_S)
            self._smooth = [s + k * (float(v) - s) for s, v in zip(self._smooth, a)]
        seen, held = self._seen
        now = face_of(self._smooth)
        held = held + dt if now == seen else 0.0
        self._seen = (now, held)
        if held + 1e-9 >= self.DWELL_S or self._last_t is None:
            self.on_face = now

    def _restart(self, face: str | None) -> None:
        self.current_face = face
        self._acc = [0.0, 0.0, 0.0]
        self._n = 0
        self._span = 0.0

    def progress(self) -> float:
        part = 0.0
        if self.current_face is not None and self.current_face not in self.faces and not self._pose_taken:
            part = min(1.0, self._span / self.hold_s) * 0.99
        return min(1.0, (len(self.faces) + part) / 6.0)

    def next_face(self) -> str | None:
        """The face to hold now: the one the board is on if it is still missing, else the first missing."""
        missing = self.missing()
        if not missing:
            return None
        return self.on_face if self.on_face in missing else missing[0]

    def message(self) -> str:
        """What to do now, from the face the board is on: hold it still there, or turn it to the next
        missing face (named with its hint), with what is left."""
        if self.done:
            return "accelerometer: all six faces done"
        missing = self.missing()
        count = f"{len(self.faces)}/6 faces done"
        on = self.on_face
        if on in missing:
            return f"accelerometer: {on} up ({FACE_HINTS[on]}): hold it still there ({count})"
        nxt = missing[0]
        turn = f"turn it to {nxt} up ({FACE_HINTS[nxt]})"
        left = f"still to do: {' '.join(missing)} ({count})"
        if on is not None:
            return f"accelerometer: {on} up is done; {turn}; {left}"
        return f"accelerometer: {turn} and hold it still; {left}"

    def solve(self, full: bool = False) -> AccelFit:
        return solve_six_position(self.faces, self.extra, full=full)

    def report(self) -> dict:
        nxt = self.next_face()
        return {"faces_done": [f for f in FACES if f in self.faces], "missing": self.missing(),
                "current_face": self.current_face, "on_face": self.on_face, "at_rest": self.detector.at_rest,
                "next_face": nxt, "next_hint": FACE_HINTS.get(nxt)}
