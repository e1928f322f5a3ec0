"""Calibration: stored per device, applied to every sample before the filter.

- `apply.Calibration`: the per-device record, its JSON form, `apply(sample)` (hot path) and
  `orient(q)` (heading offset after the filter).
- `store`: per-device files (atomic writes, one backup), `load` / `save` / `load_device`.
- `gyro_offset.GyroOffsetEstimator`: live zero-rate offset whenever the board is at rest.
- `accel_six_position`: the guided six-face procedure and its fit.
- `mag_ellipsoid`: the hard/soft-iron ellipsoid fit, its quality figures, the live `MagSweep`.
- `mounting`: the 24 axis alignments and the heading offset.
- `session.CalibrationSession`: the phases gyro -> accel -> mag for a live session (dashboard, CLI).
- `synthetic`: calibration sessions synthesized with the simulator's sensor model.
"""

from .accel_six_position import AccelFit, SixPositionCollector, solve_six_position
from .apply import FORMAT_VERSION, Calibration
from .errors import CalibrationError
from .gyro_offset import GyroOffsetEstimator
from .mag_ellipsoid import MagFit, MagSweep, SphereRegions, fit_ellipsoid, fit_sphere
from .mounting import ALIGNMENTS, alignment_matrix, alignment_name
from .session import CalibrationSession
from .store import default_dir, device_id_from_info, device_path, load, load_device, save

__all__ = [
    "ALIGNMENTS", "AccelFit", "Calibration", "CalibrationError", "CalibrationSession", "FORMAT_VERSION",
    "GyroOffsetEstimator", "MagFit", "MagSweep", "SixPositionCollector", "SphereRegions", "alignment_matrix",
    "alignment_name", "default_dir", "device_id_from_info", "device_path", "fit_ellipsoid", "fit_sphere", "load",
    "load_device", "save", "solve_six_position",
]
