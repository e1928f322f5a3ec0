"""The filter parameters a device's noise settings set (`imuscope noise --apply`, the `parameters` of
`<device>.noise.json`, gateway/calibration/noise_settings.py): which setting goes to which filter's
`Params` field, the range a value must lie in to be taken, and the `Params` a filter is built with.

Only parameters that follow from the noise are here (gateway/analysis/noise_report.py says why each):
the complementary filter's gain and its rest detector's thresholds, VQF's rest thresholds and its
bias uncertainty at rest. Fusion has none: its gyro range is the full scale, not noise; its
rejection angles are far above any tilt noise; its bias threshold has to hold the uncorrected
zero-rate offset as well. The `gyro` filter has no parameter. A setting the report gives as advice
only (the complementary filter's bias time constant) is not here.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

# setting -> (filter, path of the field in its Params, lowest, highest value taken)
APPLIED: dict[str, tuple[str, tuple[str, ...], float, float]] = {
    "complementary.gain_per_s": ("complementary", ("gain_per_s",), 0.01, 20.0),
    "complementary.rest.gyro_std_radps": ("complementary", ("rest", "gyro_std_radps"), 1e-5, 0.5),
    "complementary.rest.accel_std_mps2": ("complementary", ("rest", "accel_std_mps2"), 1e-4, 5.0),
    "vqf.rest_th_gyro_dps": ("vqf", ("rest_th_gyro_dps",), 0.01, 20.0),
    "vqf.rest_th_accel_mps2": ("vqf", ("rest_th_accel_mps2",), 1e-3, 5.0),
    "vqf.bias_sigma_rest_dps": ("vqf", ("bias_sigma_rest_dps",), 1e-4, 1.0),
}
# the names the first noise settings files used (complementary filter only)
OLD_NAMES = {"gain_per_s": "complementary.gain_per_s",
             "rest.gyro_std_radps": "complementary.rest.gyro_std_radps",
             "rest.accel_std_mps2": "complementary.rest.accel_std_mps2"}


class NoiseParameterError(ValueError):
    """A noise setting that is not a value a filter may take; the message is one line."""


def applied_values(parameters: Any) -> dict[str, float]:
    """The settings the filters take, checked: {setting: value}. Settings no filter takes are left
    out; a value that is not a finite number in its range raises NoiseParameterError (one line)."""
    if not isinstance(parameters, dict):
        raise NoiseParameterError("\"parameters\" is not an object")
    out: dict[str, float] = {}
    for key, value in parameters.items():
        name = OLD_NAMES.get(key, key)
        if name not in APPLIED or name in out:
            continue
        _, _, lo, hi = APPLIED[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise NoiseParameterError(f"{key}: {_shown(value)} is not a number")
        if not lo <= value <= hi:
            raise NoiseParameterError(f"{key}: {value:g} is outside {lo:g}..{hi:g}")
        out[name] = float(value)
    return out


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def params_for(filter_name: str, params_cls: type, applied: dict[str, float] | None):
    """The Params of `filter_name` with the applied settings in place of its defaults; None when no
    setting concerns it (the filter then builds its own defaults)."""
    mine = {APPLIED[k][1]: v for k, v in (applied or {}).items() if APPLIED[k][0] == filter_name}
    if not mine:
        return None
    return _replace(params_cls(), mine)


def _replace(params, values: dict[tuple[str, ...], float]):
    top: dict[str, Any] = {}
    nested: dict[str, dict[tuple[str, ...], float]] = {}
    for path, value in values.items():
        if len(path) == 1:
            top[path[0]] = value
        else:
            nested.setdefault(path[0], {})[path[1:]] = value
    for name, inner in nested.items():
        top[name] = _replace(getattr(params, name), inner)
    return dataclasses.replace(params, **top)


__all__ = ["APPLIED", "NoiseParameterError", "OLD_NAMES", "applied_values", "params_for"]
