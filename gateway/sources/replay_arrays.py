"""A recording's rows as a replay plays them: ReplayArrays (column arrays, every row addressable by
index and time), and an MCAP topic's rows made into them."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..outputs.mcap_reader import ImuArrays
from ..sample import ImuSample


@dataclass(frozen=True)
class ReplayArrays:
    """The usable rows of a recording (N): NaN marks an absent vector (mag without a reading; accel
    and gyro of a row that carries a fused quaternion only)."""

    t_s: np.ndarray
    accel_mps2: np.ndarray
    gyro_radps: np.ndarray
    mag_uT: np.ndarray
    quat: np.ndarray | None  # N x 4, only when some row carries a fused quaternion only

    def __len__(self) -> int:
        return len(self.t_s)

    @property
    def all_raw(self) -> bool:
        """Every row has accelerometer and gyro (a filter runs on each)."""
        return self.quat is None

    def sample(self, i: int) -> ImuSample:
        t = float(self.t_s[i])
        mag = self.mag_uT[i]
        mag_v = None if math.isnan(mag[0]) else (float(mag[0]), float(mag[1]), float(mag[2]))
        if self.quat is not None and math.isnan(self.accel_mps2[i, 0]):
            q = self.quat[i]
            return ImuSample(t_s=t, accel_mps2=None, gyro_radps=None, mag_uT=mag_v,
                             quat=(float(q[0]), float(q[1]), float(q[2]), float(q[3])))
        a, g = self.accel_mps2[i], self.gyro_radps[i]
        return ImuSample(t_s=t, accel_mps2=(float(a[0]), float(a[1]), float(a[2])),
                         gyro_radps=(float(g[0]), float(g[1]), float(g[2])), mag_uT=mag_v)


def is_mcap(path: Path) -> bool:
    return path.suffix.lower() == ".mcap"


def mcap_replay_arrays(imu: ImuArrays) -> ReplayArrays:
    """An MCAP topic's rows as the replay plays them: ours (and any Imu without an orientation) as
    raw rows for the filter; a foreign Imu with its orientation set as fused rows."""
    has_q = ~np.isnan(imu.quat[:, 0])
    raw = imu.has_raw
    fused = ~raw if imu.ours else has_q | ~raw
    if not fused.any():
        return ReplayArrays(imu.t_s, imu.accel_mps2, imu.gyro_radps, imu.mag_uT, None)
    accel, gyro = imu.accel_mps2.copy(), imu.gyro_radps.copy()
    accel[fused], gyro[fused] = np.nan, np.nan
    return ReplayArrays(imu.t_s, accel, gyro, imu.mag_uT, imu.quat)
