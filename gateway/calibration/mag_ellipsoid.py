"""Magnetometer hard- and soft-iron calibration: an ellipsoid fit to a sweep, with quality figures.

Model
-----
A magnetometer near iron reads m = S m_true + h: the hard-iron offset h (magnetized parts on the
board) shifts the sphere of Earth-field readings, the soft-iron matrix S (symmetric for induced
fields) stretches it into an ellipsoid. The correction is

    m_cal = W (m - h),   W symmetric positive definite,   |m_cal| = B for every orientation

W = S^-1 up to a factor: a sweep cannot tell a uniformly larger field from a larger sensor
gain, so W is normalized to det W = 1 (the sensor's average gain is trusted) and B, the field
strength, is what the corrected readings then measure (Earth: 25-65 uT).

Fit
---
1. Algebraic: the general quadric x^T A x + 2 b^T x + k = 0 through the (centred and scaled)
   points, least squares with |(A, b, k)| = 1 (the smallest singular vector). It must be an
   ellipsoid (A definite); its centre is h = -A^-1 b, and (x-h)^T M (x-h) = 1 with M = A / (h^T A h - k).
2. Geometric refinement (scipy least_squares, Levenberg-Marquardt) of h and the symmetric
   K = sqrtm(M) so that |K (m - h)| - 1 is small for every point (this is the error that matters).
3. B = det(K)^(-1/3), W = B K.

Quality figures (in the spirit of PJRC MotionCal)
-------------------------------------------------
- ``gaps_pct``: the sphere of directions of the corrected readings is divided into 100
  equal-area regions (`SphereRegions`, a zonal equal-area partition: two polar caps and eight
  collars); the percentage of regions with no point. A full sweep has < 15 %; half a sweep ~50 %.
- ``fit_error_pct``: RMS of (|m_cal| - B) / B over the points, %.
- ``spread_pct``: standard deviation of |m_cal| over its mean, % (``uncorrected_spread_pct``: the
  same for the raw readings, to show what the correction did).
- ``wobble_pct``: how far the centroid of the corrected points is from the origin, % of B
  (uneven coverage pulls it away; a full even sweep gives ~0).
- ``field_uT``: B; Earth's field is 25-65 uT, anything else means a magnet nearby or a wrong scale.
``ok`` is true when gaps <= 15 %, fit error <= 5 %, spread <= 4.5 %, wobble <= 8 % and
25 <= B <= 65 uT; ``problems`` lists what failed, in words.

Live sweep
----------
`MagSweep.add(m)` keeps a reading only if its direction (seen from the current centre estimate,
corrected by the current fit) is more than `min_angle_deg` from every kept point and it is at
least `min_step_uT` (1 uT) from every kept reading (a board held still gives only noise); at most
`max_points` (600) are kept: when full, a point in a sparsely filled region replaces one from
the most crowded region. It refits every `refit_every` kept points. `points()` gives the kept raw
readings [x, y, z] uT and `missing_regions()` the unit direction vectors of the regions not yet
covered (centres), both for the dashboard's point cloud; `progress()` is 0..1 towards `target_gaps_pct`.

Coverage never goes backwards: a region counts as covered once a kept reading has fallen in it as
seen through a trusted model (the ellipsoid fit, or a sphere fit to readings that span all three
dimensions and a good part of the sphere: one circle of readings, or a cluster of noise, fits many
spheres), and stays covered when a later fit moves
the points a little. `gaps_pct()`, `missing_regions()` and `progress()` all come from that one set,
so the figure, the red patches and the bar agree and only move forward. `figures()` gives the four
live numbers of MotionCal (gaps, variance as the field spread, wobble, fit error) and the field.
The final fit's own `quality` is computed afresh from its points, as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import CalibrationError

MIN_POINTS = 50
N_REGIONS = 100
EARTH_FIELD_UT = (25.0, 65.0)
LIMITS = {"gaps_pct": 15.0, "fit_error_pct": 5.0, "spread_pct": 4.5, "wobble_pct": 8.0}
FIGURES = ("gaps_pct", "spread_pct", "wobble_pct", "fit_error_pct", "field_uT")  # the live numbers
TRUSTED_SPAN = 0.01  # smallest / largest variance of the readings for a sphere fit to be trusted
TRUSTED_EXTENT = 0.25  # and their largest standard deviation, as a fraction of the sphere's radius
ADVICE = {  # what to do about each failed figure
    "gaps_pct": "turn the board through the missing orientations (the red patches)",
    "fit_error_pct": "turn it slowly and keep it away from magnets, steel and cables while sweeping",
    "spread_pct": "turn it slowly and keep it away from magnets, steel and cables while sweeping",
    "wobble_pct": "cover the sphere evenly: turn through the red patches",
    "field_uT": "move away from magnets and large iron objects (speakers, motors, steel desks), then sweep again",
}


class SphereRegions:
    """An equal-area partition of the unit sphere: two polar caps and collars of cells
    (Leopardi's recursive zonal construction for S^2). A region's area is 4 pi / n."""

    def __init__(self, n: int = N_REGIONS) -> None:
        if n < 3:
            raise ValueError("need at least 3 regions")
        self.n = n
        area = 4.0 * math.pi / n
        theta_c = math.acos(1.0 - 2.0 / n)
        collars = max(1, round((math.pi - 2.0 * theta_c) / math.sqrt(area)))
        delta = (math.pi - 2.0 * theta_c) / collars
        counts, carry = [1], 0.0
        for i in range(collars):
            t0, t1 = theta_c + i * delta, theta_c + (i + 1) * delta
            ideal = 2.0 * math.pi * (math.cos(t0) - math.cos(t1)) / area
            r = int(round(ideal + carry))
            carry += ideal - r
            counts.append(r)
        counts.append(1)
        counts[-2] += n - sum(counts)  # rounding leftovers (0 in practice)
        self.counts = counts  # regions per band, top cap first
        self.starts = np.cumsum([0] + counts[:-1])  # first region index (= area units above) per band
        centres = []
        for b, (k0, r) in enumerate(zip(self.starts.tolist(), counts)):
            if b == 0 or b == len(counts) - 1:
                centres.append((0.0, 0.0, 1.0 if b == 0 else -1.0))
                continue
            z = 1.0 - 2.0 * (k0 + r / 2.0) / n
            s = math.sqrt(max(0.0, 1.0 - z * z))
            for j in range(r):
                phi = 2.0 * math.pi * (j + 0.5) / r
                centres.append((s * math.cos(phi), s * math.sin(phi), z))
        self.centres = np.array(centres)

    def index(self, directions: np.ndarray) -> np.ndarray:
        """Region index (0..n-1) of each unit vector (k, 3)."""
        d = np.atleast_2d(np.asarray(directions, dtype=float))
        u = (1.0 - np.clip(d[:, 2], -1.0, 1.0)) * self.n / 2.0  # area units above the point
        band = np.searchsorted(self.starts, u, side="right") - 1
        band = np.clip(band, 0, len(self.counts) - 1)
        counts = np.asarray(self.counts)[band]
        frac = (np.arctan2(d[:, 1], d[:, 0]) % (2.0 * math.pi)) / (2.0 * math.pi)
        cell = np.minimum((frac * counts).astype(int), counts - 1)
        return self.starts[band] + cell

    def occupancy(self, directions: np.ndarray) -> np.ndarray:
        if len(directions) == 0:
            return np.zeros(self.n, int)
        return np.bincount(self.index(directions), minlength=self.n)


_REGIONS = SphereRegions()


@dataclass
class MagFit:
    hard_iron_uT: tuple[float, float, float]
    soft_iron: tuple[tuple[float, float, float], ...]  # W, symmetric, det 1
    field_uT: float
    quality: dict = field(default_factory=dict)

    def correct(self, m) -> np.ndarray:
        return (np.asarray(m, dtype=float) - np.asarray(self.hard_iron_uT)) @ np.asarray(self.soft_iron).T

    def require_good(self) -> None:
        """CalibrationError listing the quality problems and what to do about them, if any."""
        if not self.quality.get("ok", False):
            advice = self.quality.get("advice") or []
            raise CalibrationError("magnetometer sweep not good enough: " + "; ".join(self.quality.get("problems", []))
                                   + (". What to do: " + "; ".join(advice) if advice else ""))

    def to_json(self) -> dict:
        return {"hard_iron_uT": list(self.hard_iron_uT), "soft_iron": [list(r) for r in self.soft_iron],
                "field_uT": self.field_uT, "quality": self.quality}


def _as_points(points) -> np.ndarray:
    try:
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
    except ValueError:
        raise CalibrationError("magnetometer: points must be [x, y, z] triples") from None
    return pts[np.all(np.isfinite(pts), axis=1)]


def _sym_sqrt(m: np.ndarray) -> np.ndarray:
    w, v = np.linalg.eigh(m)
    return (v * np.sqrt(w)) @ v.T


def fit_ellipsoid(points, min_points: int = MIN_POINTS, refine: bool = True) -> MagFit:
    """Hard iron, soft iron and field strength from a sweep (see the module docstring).
    CalibrationError for too few points or a sweep that does not describe an ellipsoid."""
    pts = _as_points(points)
    if len(pts) < min_points:
        raise CalibrationError(f"magnetometer: {len(pts)} distinct readings, need at least {min_points}: "
                               "turn the board through every orientation")
    mu = pts.mean(axis=0)
    sigma = float(np.sqrt(np.mean(np.sum((pts - mu) ** 2, axis=1))))
    if sigma < 1e-6:
        raise CalibrationError("magnetometer: all readings are the same: the board did not turn")
    y = (pts - mu) / sigma
    x1, x2, x3 = y.T
    d = np.column_stack([x1 * x1, x2 * x2, x3 * x3, 2 * x1 * x2, 2 * x1 * x3, 2 * x2 * x3,
                         2 * x1, 2 * x2, 2 * x3, np.ones(len(y))])
    v = np.linalg.svd(d, full_matrices=False)[2][-1]
    a = np.array([[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]])
    b = v[6:9]
    try:
        c = -np.linalg.solve(a, b)
    except np.linalg.LinAlgError:
        raise CalibrationError("magnetometer: the readings do not lie on an ellipsoid (turn the board "
                               "through more orientations)") from None
    r = c @ a @ c - v[9]
    m = a / r if r != 0 else a * 0
    eig = np.linalg.eigvalsh(m)
    if not np.all(eig > 0) or eig.max() / eig.min() > 100.0:
        raise CalibrationError("magnetometer: the readings do not lie on an ellipsoid (turn the board "
                               "through more orientations, away from magnets)")
    k = _sym_sqrt(m)
    if refine:
        from scipy.optimize import least_squares
        iu = np.triu_indices(3)

        def unpack(p):
            kk = np.zeros((3, 3))
            kk[iu] = p[3:]
            return p[:3], kk + np.triu(kk, 1).T

        def resid(p):
            cc, kk = unpack(p)
            return np.linalg.norm((y - cc) @ kk, axis=1) - 1.0

        sol = least_squares(resid, np.concatenate([c, k[iu]]), method="lm", xtol=1e-12, ftol=1e-12)
        c2, k2 = unpack(sol.x)
        if np.all(np.linalg.eigvalsh(k2) > 0):
            c, k = c2, k2
    hard = mu + sigma * c
    k = k / sigma
    field_uT = float(np.linalg.det(k) ** (-1.0 / 3.0))
    w = k * field_uT
    w = 0.5 * (w + w.T)
    fit = MagFit(tuple(float(x) for x in hard), tuple(tuple(float(x) for x in row) for row in w), field_uT)
    fit.quality = quality(pts, fit)
    return fit


def quality(points, fit: MagFit) -> dict:
    """The quality figures of a fit over a set of raw readings (see the module docstring)."""
    pts = _as_points(points)
    cal = fit.correct(pts)
    mag = np.linalg.norm(cal, axis=1)
    b = fit.field_uT
    raw = np.linalg.norm(pts, axis=1)
    occupied = _REGIONS.occupancy(cal / mag[:, None])
    q = {
        "points": int(len(pts)),
        "gaps_pct": float(100.0 * np.count_nonzero(occupied == 0) / _REGIONS.n),
        "fit_error_pct": float(100.0 * np.sqrt(np.mean((mag - b) ** 2)) / b),
        "spread_pct": float(100.0 * np.std(mag) / np.mean(mag)),
        "uncorrected_spread_pct": float(100.0 * np.std(raw) / np.mean(raw)),
        "wobble_pct": _wobble_pct(cal / mag[:, None]),
        "field_uT": float(b),
    }
    problems, advice = [], []
    if q["gaps_pct"] > LIMITS["gaps_pct"]:
        problems.append(f"coverage gaps {q['gaps_pct']:.0f} % (max {LIMITS['gaps_pct']:.0f} %): "
                        "turn the board through the missing orientations")
        advice.append(ADVICE["gaps_pct"])
    for key, what in (("fit_error_pct", "fit error"), ("spread_pct", "field magnitude spread"),
                      ("wobble_pct", "wobble")):
        if q[key] > LIMITS[key]:
            problems.append(f"{what} {q[key]:.1f} % (max {LIMITS[key]:.1f} %)")
            advice.append(ADVICE[key])
    if not EARTH_FIELD_UT[0] <= b <= EARTH_FIELD_UT[1]:
        problems.append(f"field {b:.1f} uT is outside Earth's {EARTH_FIELD_UT[0]:.0f}-{EARTH_FIELD_UT[1]:.0f} uT "
                        "(a magnet or iron nearby?)")
        advice.append(ADVICE["field_uT"])
    q["ok"] = not problems
    q["problems"] = problems
    q["advice"] = list(dict.fromkeys(advice))  # each piece of advice once, in the order of the problems
    return q


def _wobble_pct(directions: np.ndarray) -> float:
    """|mean of the per-region mean directions| in %: each occupied region counts once, so a
    complete sweep gives ~0 however long the board dwelt where, an uneven one does not."""
    idx = _REGIONS.index(directions)
    sums = np.zeros((_REGIONS.n, 3))
    np.add.at(sums, idx, directions)
    occ = np.bincount(idx, minlength=_REGIONS.n)
    means = sums[occ > 0] / occ[occ > 0, None]
    means /= np.maximum(np.linalg.norm(means, axis=1, keepdims=True), 1e-12)
    return float(100.0 * np.linalg.norm(means.mean(axis=0)))


def fit_sphere(points) -> tuple[np.ndarray, float]:
    """Centre and radius of the least-squares sphere |m - c| = r (linear: |m|^2 = 2 c.m + r^2 - |c|^2);
    robust with a partial sweep, used while a sweep is too small for the ellipsoid."""
    pts = _as_points(points)
    if len(pts) < 4:
        raise CalibrationError("magnetometer: need at least 4 readings for a sphere")
    a = np.column_stack([2.0 * pts, np.ones(len(pts))])
    sol, *_ = np.linalg.lstsq(a, np.sum(pts ** 2, axis=1), rcond=None)
    c = sol[:3]
    r2 = sol[3] + c @ c
    if not r2 > 0:
        raise CalibrationError("magnetometer: the readings do not lie on a sphere")
    return c, float(math.sqrt(r2))


class MagSweep:
    """Collects a sweep live; see the module docstring."""

    def __init__(self, max_points: int = 600, min_angle_deg: float = 6.0, refit_every: int = 25,
                 target_gaps_pct: float = 10.0, min_points: int = MIN_POINTS, min_step_uT: float = 1.0) -> None:
        self.max_points = max_points
        self.min_step_uT = min_step_uT  # a reading this close to a kept one is noise, not a new direction
        self.cos_min = math.cos(math.radians(min_angle_deg))
        self.refit_every = refit_every
        self.target_gaps_pct = target_gaps_pct
        self.min_points = min_points
        self._pts = np.zeros((0, 3))
        self._dirs = np.zeros((0, 3))
        self._lo = np.full(3, np.inf)
        self._hi = np.full(3, -np.inf)
        self.fit: MagFit | None = None
        self._sphere: tuple[np.ndarray, float] | None = None
        self._since_fit = 0
        self._last: tuple | None = None
        self.readings = 0
        self._covered = np.zeros(_REGIONS.n, bool)  # regions ever covered (see the module docstring)
        self._trusted = False  # the current model may mark regions covered
        self._figures: dict | None = None  # the live numbers of the current model

    # -- the current centre / correction used to judge directions
    def _model(self) -> tuple[np.ndarray, np.ndarray]:
        if self.fit is not None:
            return np.asarray(self.fit.hard_iron_uT), np.asarray(self.fit.soft_iron)
        if self._sphere is not None:
            return self._sphere[0], np.eye(3)
        return (self._lo + self._hi) / 2.0, np.eye(3)

    def _recompute_dirs(self) -> None:
        h, w = self._model()
        if len(self._pts):
            v = (self._pts - h) @ w.T
            self._dirs = v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-12)

    def add(self, mag_uT) -> bool:
        """Offers one reading (raw, uT); True if it was kept."""
        if mag_uT is None:
            return False
        key = tuple(mag_uT)
        if key == self._last:  # the magnetometer holds its value between updates
            return False
        self._last = key
        m = np.asarray(mag_uT, dtype=float)
        if m.shape != (3,) or not np.all(np.isfinite(m)):
            return False
        self.readings += 1
        lo, hi = np.minimum(self._lo, m), np.maximum(self._hi, m)
        moved = self.fit is None and self._sphere is None and (np.any(lo != self._lo) or np.any(hi != self._hi))
        self._lo, self._hi = lo, hi
        if moved:
            self._recompute_dirs()
        h, w = self._model()
        v = w @ (m - h)
        n = float(np.linalg.norm(v))
        if n < 1e-9:
            return False
        d = v / n
        if len(self._dirs) and float(np.max(self._dirs @ d)) > self.cos_min:
            return False
        if len(self._pts) and float(np.min(np.sum((self._pts - m) ** 2, axis=1))) < self.min_step_uT ** 2:
            return False
        if len(self._pts) >= self.max_points:
            occ = _REGIONS.occupancy(self._dirs)
            region = int(_REGIONS.index(d)[0])
            crowded = int(np.argmax(occ))
            if occ[region] + 1 >= occ[crowded]:
                return False
            victim = int(np.flatnonzero(_REGIONS.index(self._dirs) == crowded)[0])
            self._pts = np.delete(self._pts, victim, axis=0)
            self._dirs = np.delete(self._dirs, victim, axis=0)
        self._pts = np.vstack([self._pts, m])
        self._dirs = np.vstack([self._dirs, d])
        if self._trusted:
            self._covered[int(_REGIONS.index(d)[0])] = True
        self._since_fit += 1
        if len(self._pts) >= 20 and (self._since_fit >= self.refit_every
                                     or (self._sphere is None and self.fit is None)):
            self.refit()
        return True

    def refit(self) -> MagFit | None:
        """Sphere fit first; the ellipsoid once the sphere-based coverage is at least half the
        sphere, and only if it is plausible (a fit from a lopsided sweep can run away)."""
        self._since_fit = 0
        try:
            self._sphere = fit_sphere(self._pts)
        except CalibrationError:
            pass
        if self.fit is None:
            self._recompute_dirs()
        if len(self._pts) >= self.min_points and self._sphere is not None:
            centre, radius = self._sphere
            gaps_now = self._occupied_gaps_pct()
            if gaps_now <= 40.0:
                try:
                    fit = fit_ellipsoid(self._pts, min_points=self.min_points)
                except CalibrationError:
                    fit = None
                if fit is not None:
                    eig = np.linalg.eigvalsh(np.asarray(fit.soft_iron))
                    plausible = (np.linalg.norm(np.asarray(fit.hard_iron_uT) - centre) < 0.3 * radius
                                 and 0.7 * radius < fit.field_uT < 1.4 * radius
                                 and fit.quality["fit_error_pct"] < 10.0
                                 and eig.max() / eig.min() < 1.5  # real soft iron is mild
                                 and fit.quality["gaps_pct"] <= gaps_now + 10.0)
                    if plausible:
                        self.fit = fit
        self._recompute_dirs()
        self._update_coverage()
        return self.fit

    def _update_coverage(self) -> None:
        """Trust the model (see the module docstring), then mark the regions its points fall in."""
        if self.fit is not None:
            self._trusted = True
            model = self.fit
        elif self._sphere is not None:
            span = np.linalg.eigvalsh(np.cov(self._pts.T)) if len(self._pts) >= 4 else np.zeros(3)
            centre, radius = self._sphere
            model = MagFit(tuple(float(v) for v in centre), ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
                           radius)
            self._trusted = bool(span[-1] > 0 and span[0] / span[-1] > TRUSTED_SPAN
                                 and math.sqrt(span[-1]) > TRUSTED_EXTENT * radius)
        else:
            return
        q = quality(self._pts, model)
        self._figures = {k: q[k] for k in FIGURES if k != "gaps_pct"}
        if self._trusted:
            self._covered |= _REGIONS.occupancy(self._dirs) > 0

    def centre_uT(self) -> list[float]:
        """The current centre estimate (the fit's hard iron, else the sphere's or the box's centre), uT."""
        return [float(v) for v in self._model()[0]]

    def points(self) -> list[list[float]]:
        """Kept raw readings, uT."""
        return self._pts.tolist()

    def corrected_points(self) -> list[list[float]]:
        """Kept readings through the current fit (or centred on the box midpoint), uT."""
        h, w = self._model()
        return ((self._pts - h) @ w.T).tolist()

    def gaps_pct(self) -> float:
        """Regions not yet covered, % (never rises during a sweep)."""
        return float(100.0 * np.count_nonzero(~self._covered) / _REGIONS.n)

    def _occupied_gaps_pct(self) -> float:
        """Regions without a kept point under the current model, % (moves with the model)."""
        return float(100.0 * np.count_nonzero(_REGIONS.occupancy(self._dirs) == 0) / _REGIONS.n)

    def missing_regions(self) -> list[list[float]]:
        """Unit vectors (centres of the regions not yet covered) in the corrected frame: where to turn next."""
        return _REGIONS.centres[~self._covered].tolist()

    def figures(self) -> dict:
        """The live numbers: gaps (the coverage above), field spread ("variance"), wobble and fit
        error of the current model (null until a first sphere fit), and its field, uT."""
        out = {k: None for k in FIGURES}
        if self._figures is not None:
            out.update(self._figures)
        out["gaps_pct"] = self.gaps_pct()
        return out

    @property
    def count(self) -> int:
        return len(self._pts)

    @property
    def done(self) -> bool:
        return (self.fit is not None and self.count >= self.min_points
                and self.gaps_pct() <= self.target_gaps_pct and self.fit.quality.get("ok", False))

    def progress(self) -> float:
        filled = 1.0 - self.gaps_pct() / 100.0
        goal = 1.0 - self.target_gaps_pct / 100.0
        p = min(1.0, filled / goal) * min(1.0, self.count / self.min_points)
        return 1.0 if self.done else min(p, 0.99)

    def message(self) -> str:
        if self.done:
            return f"magnetometer: sweep complete ({self.count} points)"
        return (f"magnetometer: turn the board slowly through every orientation; {self.count} points, "
                f"gaps {self.gaps_pct():.0f} % (goal <= {self.target_gaps_pct:.0f} %)")

    def solve(self) -> MagFit:
        return fit_ellipsoid(self._pts, min_points=self.min_points)

    def report(self, include_points: bool = False) -> dict:
        out = {"points_count": self.count, "gaps_pct": self.gaps_pct(), "figures": self.figures(),
               "quality": None if self.fit is None else self.fit.quality,
               "hard_iron_uT": None if self.fit is None else list(self.fit.hard_iron_uT)}
        if include_points:
            out["points_uT"] = [[round(v, 2) for v in p] for p in self.points()]
            out["missing_regions"] = [[round(v, 4) for v in p] for p in self.missing_regions()]
        return out
