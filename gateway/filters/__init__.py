"""Orientation filters, by name. `make_filter("complementary")` is the default."""

from __future__ import annotations

from .base import OrientationFilter
from .complementary import ComplementaryFilter, ComplementaryParams
from .gyro_integration import GyroIntegrationFilter

FILTERS: dict[str, type[OrientationFilter]] = {
    ComplementaryFilter.name: ComplementaryFilter,
    GyroIntegrationFilter.name: GyroIntegrationFilter,
}
DEFAULT_FILTER = ComplementaryFilter.name


def run_over_arrays(orientation_filter: OrientationFilter, t_s, gyro_radps, accel_mps2, mag_uT=None):
    """Runs a filter over whole arrays (N, N x 3...) and returns the N x 4 estimates (w, x, y, z)."""
    import numpy as np
    out = np.empty((len(t_s), 4))
    t_list, g_list, a_list = np.asarray(t_s).tolist(), np.asarray(gyro_radps).tolist(), np.asarray(accel_mps2).tolist()
    m_list = np.asarray(mag_uT).tolist() if mag_uT is not None else [None] * len(t_list)
    update = orientation_filter.update
    for i, (t, g, a, m) in enumerate(zip(t_list, g_list, a_list, m_list)):
        out[i] = update(t, tuple(g), tuple(a), None if m is None else tuple(m))
    return out


def make_filter(name: str = DEFAULT_FILTER) -> OrientationFilter:
    try:
        cls = FILTERS[name]
    except KeyError:
        raise ValueError(f"unknown filter {name!r}; choose one of: {', '.join(FILTERS)}") from None
    return cls()


__all__ = ["FILTERS", "DEFAULT_FILTER", "OrientationFilter", "make_filter",
           "ComplementaryFilter", "ComplementaryParams", "GyroIntegrationFilter", "run_over_arrays"]
