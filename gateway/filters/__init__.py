"""Orientation filters, by name: `make_filter(name)`; `make_filter()` gives the default, `vqf`
(DEFAULT_FILTER: the most accurate on BROAD among the fast ones, see the README's Filters).

| name | what |
|---|---|
| `complementary` | the thesis filter made right: tunable gain, gyro-bias estimation, gated tilt and magnetometer heading correction (own code) |
| `gyro` | gyro integration only (the thesis's comparison: it drifts) |
| `vqf` | VQF (Laidig & Seel), the `vqf` package, bias clip 5 deg/s |
| `fusion` | x-io Fusion (revised Madgwick), the `imufusion` package, ENU, with its bias module |

Every filter: `update(t_s, gyro_radps, accel_mps2, mag_uT|None) -> (w, x, y, z)`, `health()`,
`describe()`, `run_batch(t, gyro, accel, mag) -> (N, 4)`; 6D automatically without recent mag.
"""

from __future__ import annotations

from .base import MAG_HOLD_S, OrientationFilter
from .complementary import ComplementaryFilter, ComplementaryParams
from .fusion_filter import FusionFilter, FusionParams
from .gyro_integration import GyroIntegrationFilter
from .noise_params import params_for
from .vqf_filter import VQFFilter, VQFParams

FILTERS: dict[str, type[OrientationFilter]] = {
    ComplementaryFilter.name: ComplementaryFilter,
    GyroIntegrationFilter.name: GyroIntegrationFilter,
    VQFFilter.name: VQFFilter,
    FusionFilter.name: FusionFilter,
}
DEFAULT_FILTER = VQFFilter.name  # best on BROAD among the fast ones: see README


def run_over_arrays(orientation_filter: OrientationFilter, t_s, gyro_radps, accel_mps2, mag_uT=None):
    """Runs a filter over whole arrays (N, N x 3...) per sample, as the gateway does, and returns the
    N x 4 estimates (w, x, y, z). Rows of mag_uT with a NaN are "no new reading" (None)."""
    return OrientationFilter.run_batch(orientation_filter, t_s, gyro_radps, accel_mps2, mag_uT)


def make_filter(name: str = DEFAULT_FILTER, noise: dict[str, float] | None = None) -> OrientationFilter:
    """A fresh filter `name`; `noise`: the device's noise settings the filters take
    (`noise_params.applied_values`), in place of the defaults of the parameters they set."""
    try:
        cls = FILTERS[name]
    except KeyError:
        raise ValueError(f"unknown filter {name!r}; choose one of: {', '.join(FILTERS)}") from None
    return cls(params_for(name, cls.Params, noise)) if noise else cls()


__all__ = ["FILTERS", "DEFAULT_FILTER", "MAG_HOLD_S", "OrientationFilter", "make_filter",
           "ComplementaryFilter", "ComplementaryParams", "GyroIntegrationFilter",
           "VQFFilter", "VQFParams", "FusionFilter", "FusionParams", "run_over_arrays"]
