"""The noise report of a recording of the board lying still: per axis of the gyroscope, the
accelerometer and the magnetometer, the overlapping Allan deviation (gateway/analysis/allan.py), its
IEEE Std 952 terms, a Welch power spectral density (scipy.signal.welch), how long the recording must
be for each figure, whether the board stayed still, the datasheets beside it, and the filter
parameters the noise implies.

Conventions. White noise N is the -1/2 line of the Allan deviation read at tau = 1 s (unit/sqrt(Hz),
= unit/sqrt(s) x s: deg/sqrt(h) = 60 N in deg/s/sqrt(Hz) for the gyro, m/s/sqrt(h) = 60 N in m/s^2/sqrt(Hz)
for the accelerometer). That is the level of the two-sided PSD; the one-sided density, which a
datasheet's "noise density" means (rms = density x sqrt(bandwidth)) and which the Welch PSD shows,
is sqrt(2) N: the datasheet comparison uses that one. Everything is SI inside the report (rad/s,
m/s^2, uT); the gyro figures are also given in the customary deg units, named in their keys.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..filters.complementary import ComplementaryParams
from ..filters.noise_params import APPLIED
from ..filters.rest_detector import RestParams
from ..filters.vqf_filter import VQFParams
from ..units import STANDARD_GRAVITY_M_S2
from .allan import BIAS_FACTOR, AllanCurve, clusters_for, fit_terms, overlapping_adev, relative_error

AXES = ("x", "y", "z")
SENSORS = {  # name: (RecordingArrays field, SI unit)
    "gyro": ("gyro_radps", "rad/s"),
    "accel": ("accel_mps2", "m/s^2"),
    "mag": ("mag_uT", "uT"),
}
# Datasheets (2013 editions): one-sided noise densities in SI per sqrt(Hz)
DATASHEET = {
    "gyro": {"part": "L3GD20H", "density": math.radians(0.011), "text": "rate noise density 0.011 dps/sqrt(Hz) typ."},
    "accel": {"part": "LSM303DLHC", "density": 220e-6 * STANDARD_GRAVITY_M_S2,
              "text": "acceleration noise density 220 ug/sqrt(Hz) typ. (normal mode)"},
    "mag": {"part": "LSM303DLHC", "density": None, "text": "the datasheet gives no magnetometer noise figure"},
}
MIN_STILL_S = 120.0  # below this the report warns: too short for anything beyond the white noise
WHITE_REL_ERROR = 0.10  # the white noise is read where its point has this relative error
OTHER_REL_ERROR = 0.25  # bias instability and random walk: this
REST_FACTOR = 4.0  # implied rest thresholds: this many times the still board's own spread
VQF_REST_FACTOR = 3.0  # VQF's, which every single reading must pass: P(chi2_3 > 27) ~ 6e-6
VQF_BIAS_SIGMA_INIT_DPS = 0.5  # VQF's biasSigmaInit and biasForgettingTime (its defaults, which the
VQF_BIAS_FORGETTING_S = 100.0  # wrapper keeps): its bias random walk is 0.1 x sigma_init per sqrt(T)
PSD_POINTS = 160  # log-spaced frequency bins kept for the report


class NoiseReportError(ValueError):
    """The recording cannot give a noise report; the message is one line."""


@dataclass(frozen=True)
class StillCheck:
    windows: int
    moving_windows: int
    first_moving_t_s: float | None

    def as_dict(self, window_s: float) -> dict:
        return {"window_s": window_s, "windows": self.windows, "moving_windows": self.moving_windows,
                "moving_s": self.moving_windows * window_s, "first_moving_t_s": self.first_moving_t_s}


def check_still(t_s: np.ndarray, gyro: np.ndarray, accel: np.ndarray, rate_hz: float,
                params: RestParams = RestParams()) -> StillCheck:
    """The rest detector's test (gateway/filters/rest_detector.py: the spread of gyro and accelerometer
    over a window, the mean gyro rate) on consecutive windows of `params.window_s`, vectorized."""
    m = max(2, int(round(params.window_s * rate_hz)))
    k = len(t_s) // m
    if k == 0:
        return StillCheck(0, 0, None)
    g = gyro[:k * m].reshape(k, m, 3)
    a = accel[:k * m].reshape(k, m, 3)
    g_spread = np.sqrt(g.var(axis=1).sum(axis=1))
    a_spread = np.sqrt(a.var(axis=1).sum(axis=1))
    g_mean = np.linalg.norm(g.mean(axis=1), axis=1)
    moving = (g_spread > params.gyro_std_radps) | (a_spread > params.accel_std_mps2) | \
             (g_mean > params.max_offset_radps)
    first = float(t_s[int(np.argmax(moving)) * m]) if moving.any() else None
    return StillCheck(k, int(moving.sum()), first)


def _log_bins(f: np.ndarray, p: np.ndarray, points: int) -> tuple[np.ndarray, np.ndarray]:
    """The PSD averaged in log-spaced frequency bins (DC left out)."""
    f, p = f[1:], p[1:]
    if len(f) <= points:
        return f, p
    edges = np.logspace(math.log10(f[0]), math.log10(f[-1]) + 1e-12, points + 1)
    idx = np.clip(np.searchsorted(edges, f, side="right") - 1, 0, points - 1)
    counts = np.bincount(idx, minlength=points)
    keep = counts > 0
    fb = np.bincount(idx, weights=f, minlength=points)[keep] / counts[keep]
    pb = np.bincount(idx, weights=p, minlength=points)[keep] / counts[keep]
    return fb, pb


def _welch(x: np.ndarray, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    from scipy.signal import welch
    n = x.shape[0]
    nperseg = int(2 ** math.floor(math.log2(max(16, min(n, rate_hz * 64)))))
    f, p = welch(x - x.mean(axis=0), fs=rate_hz, nperseg=min(nperseg, n), axis=0, detrend=False)
    return f, p  # one-sided PSD, unit^2/Hz


def _r(v: float | None, digits: int = 4) -> float | None:
    if v is None or not math.isfinite(v):
        return None
    return float(f"{v:.{digits}g}")


def _needs(figure_tau_s: float, rel_error: float) -> float:
    """How long a still recording must be for a point at `figure_tau_s` to have `rel_error`."""
    return figure_tau_s * clusters_for(rel_error)


def _axis_report(curve: AllanCurve, j: int, rate_hz: float, duration_s: float, psd_f, psd_p) -> dict:
    terms = fit_terms(curve, j, rate_hz)
    adev = curve.adev[:, j]
    i_min = int(np.argmin(adev))
    tau_min = float(curve.tau_s[i_min])
    rel_min = float(relative_error(curve.clusters[i_min]))
    # the PSD's white level: the median of the top two octaves below Nyquist/2 (above the drift)
    band = (psd_f >= rate_hz / 16) & (psd_f <= rate_hz / 4)
    psd_white = math.sqrt(float(np.median(psd_p[band]))) if band.any() else None
    fb, pb = _log_bins(psd_f, psd_p, PSD_POINTS)
    crossing = None  # where the random walk rises above the bias plateau
    if terms.random_walk > 0 and terms.bias_instability > 0:
        crossing = 3.0 * (BIAS_FACTOR * terms.bias_instability) ** 2 / terms.random_walk ** 2
    longest = float(curve.tau_s[-1])
    at_end = i_min == len(adev) - 1  # still falling at the longest tau: no minimum seen yet
    needs = {
        "white": _needs(1.0, WHITE_REL_ERROR),
        # not seen in this recording (no minimum, no rising slope): at least three times as long
        "bias_instability": 3.0 * duration_s if at_end else _needs(tau_min, OTHER_REL_ERROR),
        "random_walk": _needs(max(3.0, crossing), OTHER_REL_ERROR) if crossing and crossing < longest
        else 3.0 * duration_s,
    }
    return {
        "white": _r(terms.white),  # N, unit/sqrt(Hz) (the -1/2 line at tau = 1 s)
        "density_one_sided": _r(math.sqrt(2.0) * terms.white),
        "psd_white_density": _r(psd_white),  # the Welch PSD's level near Nyquist/8 (one-sided)
        "bias_instability": _r(terms.bias_instability),  # B
        "bias_instability_tau_s": _r(terms.tau_of_minimum_s or tau_min),
        "random_walk": _r(terms.random_walk),  # K, unit/sqrt(s) (the +1/2 line at tau = 3 s)
        "random_walk_from_tau_s": _r(crossing),
        "minimum": {"tau_s": _r(tau_min), "adev": _r(float(adev[i_min])),
                    "bias_instability": _r(float(adev[i_min]) / BIAS_FACTOR), "rel_error": _r(rel_min, 3)},
        "needs_s": {k: _r(v, 3) for k, v in needs.items()},
        "enough": {k: bool(duration_s >= v) for k, v in needs.items()},
        "allan": {"tau_s": [_r(v) for v in curve.tau_s], "adev": [_r(v) for v in adev],
                  "lo": [_r(v) for v in adev * (1 - curve.rel_error)],
                  "hi": [_r(v) for v in adev * (1 + curve.rel_error)],
                  "clusters": [_r(v, 3) for v in curve.clusters],
                  "fit": [_r(v) for v in terms.adev(curve.tau_s)]},
        "psd": {"f_hz": [_r(v) for v in fb], "density": [_r(math.sqrt(v)) for v in pb]},
    }


def _mean(values) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.mean(v)) if v else None


def _summary(name: str, axes: dict) -> dict:
    """The board's figures: the mean of the three axes, in the customary units too."""
    white = _mean(a["white"] for a in axes.values())
    bias = _mean(a["bias_instability"] for a in axes.values())
    walk = _mean(a["random_walk"] for a in axes.values())
    tau = _mean(a["bias_instability_tau_s"] for a in axes.values())
    out = {"white": _r(white), "density_one_sided": _r(None if white is None else math.sqrt(2) * white),
           "bias_instability": _r(bias), "bias_instability_tau_s": _r(tau), "random_walk": _r(walk)}
    if name == "gyro" and white is not None:
        deg = math.degrees
        out.update({
            "arw_deg_rth": _r(deg(white) * 60.0),  # angle random walk, deg/sqrt(h)
            "density_dps_rthz": _r(deg(white) * math.sqrt(2)),  # one-sided, as the datasheet
            "bias_instability_deg_h": _r(deg(bias) * 3600.0),
            "rrw_deg_h_rth": _r(deg(walk) * 3600.0 * 60.0),  # rate random walk, deg/h/sqrt(h)
        })
    if name == "accel" and white is not None:
        out.update({
            "vrw_mps_rth": _r(white * 60.0),  # velocity random walk, m/s/sqrt(h)
            "density_ug_rthz": _r(white * math.sqrt(2) / STANDARD_GRAVITY_M_S2 * 1e6),
            "bias_instability_ug": _r(bias / STANDARD_GRAVITY_M_S2 * 1e6),
        })
    sheet = DATASHEET[name]
    ratio = None if sheet["density"] is None or white is None else math.sqrt(2) * white / sheet["density"]
    out["needs_s"] = {k: max(a["needs_s"][k] for a in axes.values()) for k in ("white", "bias_instability",
                                                                             "random_walk")}
    out["enough"] = {k: all(a["enough"][k] for a in axes.values()) for k in out["needs_s"]}
    out["datasheet"] = {"part": sheet["part"], "says": sheet["text"], "density": _r(sheet["density"]),
                        "board_over_datasheet": _r(ratio, 3)}
    return out


def _implied_parameters(sensors: dict, rate_hz: float) -> list[dict]:
    """Filter parameters that follow from the noise, beside the current defaults. `applies`: the
    filters take it from the device's noise settings (gateway/filters/noise_params.py); a value
    outside the range a filter takes is clipped to it (and says so)."""
    out = []
    rest, comp, vqf = RestParams(), ComplementaryParams(), VQFParams()
    gyro, accel = sensors.get("gyro"), sensors.get("accel")

    def add(parameter: str, current: float, implied: float | None, why: str, digits: int = 4) -> None:
        applies = parameter in APPLIED
        if applies and implied is not None:
            lo, hi = APPLIED[parameter][2:]
            if not lo <= implied <= hi:
                why += f" (clipped from {implied:.3g} to {lo:g}..{hi:g})"
                implied = min(max(implied, lo), hi)
        out.append({"parameter": parameter, "filter": parameter.split(".", 1)[0], "current": _r(current),
                    "implied": _r(implied, digits), "applies": applies, "why": why})

    if gyro is not None:
        spread = math.sqrt(sum((a["white"] or 0.0) ** 2 * rate_hz for a in gyro["axes"].values()))
        add("complementary.rest.gyro_std_radps", rest.gyro_std_radps, REST_FACTOR * spread,
            f"{REST_FACTOR:g} x the still gyro's spread at {rate_hz:g} Hz (root of the summed per-axis variances)")
        add("vqf.rest_th_gyro_dps", vqf.rest_th_gyro_dps, VQF_REST_FACTOR * math.degrees(spread),
            f"{VQF_REST_FACTOR:g} x the still gyro's spread at {rate_hz:g} Hz: VQF tests every reading, so a "
            "still board passes its 1.5 s nearly always")
        white_dps = math.degrees(gyro["summary"]["white"] or 0.0)
        floor_dps = math.degrees(_mean(a["minimum"]["adev"] for a in gyro["axes"].values()) or 0.0)
        walk = 0.1 * VQF_BIAS_SIGMA_INIT_DPS / math.sqrt(VQF_BIAS_FORGETTING_S)
        sigma = max(math.sqrt(white_dps * walk), floor_dps)
        add("vqf.bias_sigma_rest_dps", vqf.bias_sigma_rest_dps, sigma,
            "the steady uncertainty of a bias estimate fed the gyro's white noise under VQF's bias random walk "
            f"({VQF_BIAS_SIGMA_INIT_DPS / 10:g} dps per sqrt({VQF_BIAS_FORGETTING_S:g} s)), not below the Allan "
            "minimum (no average knows the bias better)")
        tau = comp.bias_time_constant_s
        curve_at = _mean(float(np.interp(tau, a["allan"]["tau_s"], a["allan"]["adev"])) for a in gyro["axes"].values())
        add("complementary.bias_time_constant_s", tau, gyro["summary"]["bias_instability_tau_s"],
            f"advice, not applied: averaging longer than the Allan minimum gains nothing; at {tau:g} s the bias "
            f"estimate's noise is about {_r(curve_at, 3)} rad/s per axis (the Allan deviation there), and a long "
            "time constant slows the first bias estimate")
    if accel is not None:
        spread = math.sqrt(sum((a["white"] or 0.0) ** 2 * rate_hz for a in accel["axes"].values()))
        add("complementary.rest.accel_std_mps2", rest.accel_std_mps2, REST_FACTOR * spread,
            f"{REST_FACTOR:g} x the still accelerometer's spread at {rate_hz:g} Hz")
        add("vqf.rest_th_accel_mps2", vqf.rest_th_accel_mps2, VQF_REST_FACTOR * spread,
            f"{VQF_REST_FACTOR:g} x the still accelerometer's spread at {rate_hz:g} Hz")
    if gyro is not None and accel is not None and accel["summary"]["white"]:
        gain = gyro["summary"]["white"] * STANDARD_GRAVITY_M_S2 / accel["summary"]["white"]
        add("complementary.gain_per_s", comp.gain_per_s, gain,
            "where the gyro's angle random walk over 1/gain equals the accelerometer's tilt noise averaged "
            "over it (noise alone: linear acceleration in motion asks for less)", digits=3)
    return out


def noise_report(t_s: np.ndarray, arrays: dict[str, np.ndarray], source: str = "") -> dict:
    """arrays: {"gyro": (N,3) rad/s, "accel": (N,3) m/s^2, "mag": (N,3) uT} (any may be missing or NaN)."""
    t_s = np.asarray(t_s, dtype=float)
    n = len(t_s)
    if n < 64:
        raise NoiseReportError(f"{n} samples: a noise report needs a still recording of a few minutes")
    dt = np.diff(t_s)
    if not np.all(dt > 0):
        raise NoiseReportError("the time stamps do not increase: not one continuous recording")
    rate_hz = 1.0 / float(np.median(dt))
    gaps = int(np.sum(dt > 1.5 / rate_hz))
    duration = float(t_s[-1] - t_s[0]) + 1.0 / rate_hz
    warnings = []
    if gaps:
        warnings.append(f"{gaps} gaps in the time stamps (longer than 1.5 sample periods): samples were lost; "
                        "the figures treat the samples as evenly spaced")
    if duration < MIN_STILL_S:
        warnings.append(f"only {duration:.0f} s: too short for anything beyond the white noise "
                        f"(record at least {MIN_STILL_S / 60:.0f} min still; an hour shows the bias instability)")
    sensors: dict[str, dict] = {}
    for name, x in arrays.items():
        x = np.asarray(x, dtype=float)
        if x.shape != (n, 3) or not np.isfinite(x).all():
            continue  # a sensor the recording lacks (or lacks in places) is left out
        curve = overlapping_adev(x, rate_hz)
        f, p = _welch(x, rate_hz)
        axes = {ax: _axis_report(curve, j, rate_hz, duration, f, p[:, j]) for j, ax in enumerate(AXES)}
        sensors[name] = {"unit": SENSORS[name][1], "axes": axes}
        sensors[name]["summary"] = _summary(name, axes)
        summary = sensors[name]["summary"]
        for figure, need in summary["needs_s"].items():
            if not summary["enough"][figure]:
                unseen = need >= 3.0 * duration - 1e-6  # its slope was not reached: a lower bound
                warnings.append(f"{name}: the {figure.replace('_', ' ')} needs {'at least' if unseen else 'about'} "
                                f"{need / 60:.0f} min still "
                                f"to be read to {WHITE_REL_ERROR if figure == 'white' else OTHER_REL_ERROR:.0%}; "
                                f"this recording has {duration / 60:.1f} min")
    if not sensors:
        raise NoiseReportError("no sensor with values in every row (gyro, accelerometer or magnetometer)")
    still = None
    if "gyro" in arrays and "accel" in arrays and np.isfinite(arrays["gyro"]).all() and \
            np.isfinite(arrays["accel"]).all():
        params = RestParams()
        check = check_still(t_s, np.asarray(arrays["gyro"], float), np.asarray(arrays["accel"], float), rate_hz, params)
        still = check.as_dict(params.window_s)
        if check.moving_windows:
            warnings.append(f"the board moved: {check.moving_windows} of {check.windows} windows of "
                            f"{params.window_s:g} s were not at rest (first at t = {check.first_moving_t_s:.1f} s); "
                            "the figures include the motion: record it lying still")
    return {
        "type": "noise_report",
        "source": source,
        "samples": n,
        "rate_hz": _r(rate_hz, 6),
        "duration_s": _r(duration, 6),
        "still": still,
        "warnings": warnings,
        "sensors": sensors,
        "filter_parameters": _implied_parameters(sensors, rate_hz),
        "conventions": "N: Allan deviation's -1/2 line at tau = 1 s (two-sided PSD level); one-sided density "
                       "(datasheets, Welch) = sqrt(2) N; B: plateau / 0.664; K: +1/2 line at tau = 3 s; SI units",
    }
