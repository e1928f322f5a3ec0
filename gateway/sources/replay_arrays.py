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
    and gyro marked unknown or not recorded). A row whose `quat` is not NaN plays that recorded
    orientation (a fused source); its accelerometer and gyro, where the file has them, go along
    for the charts, and `refiltered()` plays them through the filter instead."""

    t_s: np.ndarray
    accel_mps2: np.ndarray
    gyro_radps: np.ndarray
    mag_uT: np.ndarray
    quat: np.ndarray | None  # N x 4, only when some row plays a recorded orientation (NaN: the others)

    def __len__(self) -> int:
        return len(self.t_s)

    @property
    def all_raw(self) -> bool:
        """Every row has accelerometer and gyro (a filter runs on each)."""
        return self.quat is None

    def refilterable(self) -> bool:
        """Some row playing a recorded orientation has the accelerometer and gyro a filter needs."""
        if self.quat is None:
            return False
        fused = ~np.isnan(self.quat[:, 0])
        return bool((fused & np.isfinite(self.accel_mps2[:, 0]) & np.isfinite(self.gyro_radps[:, 0])).any())

    def refiltered(self) -> ReplayArrays:
        """The same rows with the recorded orientation left out wherever the accelerometer and gyro
        are there (the filter runs on them); a row without them keeps its recorded orientation."""
        if self.quat is None:
            return self
        raw = np.isfinite(self.accel_mps2[:, 0]) & np.isfinite(self.gyro_radps[:, 0])
        if raw.all():
            return ReplayArrays(self.t_s, self.accel_mps2, self.gyro_radps, self.mag_uT, None)
        quat = self.quat.copy()
        quat[raw] = np.nan
        return ReplayArrays(self.t_s, self.accel_mps2, self.gyro_radps, self.mag_uT, quat)

    def sample(self, i: int) -> ImuSample:
        t = float(self.t_s[i])
        mag = self.mag_uT[i]
        mag_v = None if math.isnan(mag[0]) else (float(mag[0]), float(mag[1]), float(mag[2]))
        a, g = self.accel_mps2[i], self.gyro_radps[i]
        accel = None if math.isnan(a[0]) else (float(a[0]), float(a[1]), float(a[2]))
        gyro = None if math.isnan(g[0]) else (float(g[0]), float(g[1]), float(g[2]))
        if self.quat is not None and not math.isnan(self.quat[i, 0]):
            q = self.quat[i]
            return ImuSample(t_s=t, accel_mps2=accel, gyro_radps=gyro, mag_uT=mag_v,
                             quat=(float(q[0]), float(q[1]), float(q[2]), float(q[3])))
        return ImuSample(t_s=t, accel_mps2=accel, gyro_radps=gyro, mag_uT=mag_v)


def is_mcap(path: Path) -> bool:
    return path.suffix.lower() == ".mcap"


def mcap_replay_arrays(imu: ImuArrays) -> ReplayArrays:
    """An MCAP topic's rows as the replay plays them: ours (and any Imu without an orientation) as
    raw rows for the filter; a foreign Imu with its orientation set plays that orientation (its raw
    fields kept beside it: `ReplayArrays.refiltered`)."""
    has_q = ~np.isnan(imu.quat[:, 0])
    raw = imu.has_raw
    fused = (~raw if imu.ours else has_q | ~raw) & has_q
    if not fused.any():
        return ReplayArrays(imu.t_s, imu.accel_mps2, imu.gyro_radps, imu.mag_uT, None)
    quat = imu.quat.copy()
    quat[~fused] = np.nan
    return ReplayArrays(imu.t_s, imu.accel_mps2, imu.gyro_radps, imu.mag_uT, quat)
