"""Tells when the sensor is at rest: over the last `window_s` seconds, the gyro and accelerometer
barely varied, and the mean gyro rate is small enough to be a zero-rate offset rather than a turn.

Sliding-window sums make each update O(1). While at rest, `gyro_mean_radps` is the average gyro
reading over the window: the zero-rate offset. (A slow, perfectly steady turn about the vertical
below `max_offset_radps` looks the same to a gyro + accelerometer; nothing without a
magnetometer can tell the two apart.)
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from ..sample import Vector3

_RESUM_EVERY = 10_000  # recompute the running sums now and then so rounding cannot accumulate


@dataclass(frozen=True)
class RestParams:
    window_s: float = 1.0
    """How long the sensor must be still before it counts as at rest, s."""
    gyro_std_radps: float = math.radians(1.0)
    """Max spread of the gyro over the window (root of the summed per-axis variances), rad/s.
    L3GD20H noise at 400 Hz is ~0.16 deg/s per axis."""
    accel_std_mps2: float = 0.3
    """Max spread of the accelerometer over the window, m/s^2 (LSM303DLHC noise ~0.03 m/s^2)."""
    max_offset_radps: float = math.radians(5.0)
    """A mean rate above this is motion, not offset (L3GD20H zero-rate level: a few deg/s), rad/s."""


class RestDetector:
    def __init__(self, params: RestParams = RestParams()) -> None:
        self.params = params
        self.at_rest = False
        self.gyro_mean_radps: Vector3 = (0.0, 0.0, 0.0)
        self._window: deque[tuple[float, tuple[float, ...]]] = deque()
        self._sum = [0.0] * 6
        self._sum_sq = [0.0] * 6
        self._span_s = 0.0
        self._updates = 0

    def update(self, dt_s: float, gyro_radps: Vector3, accel_mps2: Vector3) -> bool:
        p = self.params
        values = (*gyro_radps, *accel_mps2)
        self._window.append((dt_s, values))
        self._span_s += dt_s
        for i, v in enumerate(values):
            self._sum[i] += v
            self._sum_sq[i] += v * v
        while len(self._window) > 1 and self._span_s - self._window[0][0] >= p.window_s:
            old_dt, old = self._window.popleft()
            self._span_s -= old_dt
            for i, v in enumerate(old):
                self._sum[i] -= v
                self._sum_sq[i] -= v * v
        self._updates += 1
        if self._updates % _RESUM_EVERY == 0:
            self._resum()
        if self._span_s < p.window_s * 0.99:
            self.at_rest = False
            return False
        n = len(self._window)
        means = [s / n for s in self._sum]
        variances = [max(0.0, sq / n - m * m) for sq, m in zip(self._sum_sq, means)]
        gyro_mean = (means[0], means[1], means[2])
        self.at_rest = (
            sum(variances[:3]) < p.gyro_std_radps ** 2
            and sum(variances[3:]) < p.accel_std_mps2 ** 2
            and gyro_mean[0] ** 2 + gyro_mean[1] ** 2 + gyro_mean[2] ** 2 < p.max_offset_radps ** 2
        )
        if self.at_rest:
            self.gyro_mean_radps = gyro_mean
        return self.at_rest

    def accel_window(self) -> tuple[tuple[float, float, float], int, float]:
        """The accelerometer over the window: (sum of the readings, their count, the span in s); at rest,
        sum / count is the still reading itself (the window is the stillness that was detected)."""
        return (self._sum[3], self._sum[4], self._sum[5]), len(self._window), self._span_s

    def reset(self) -> None:
        self.__init__(self.params)

    def _resum(self) -> None:
        self._sum = [sum(v[i] for _, v in self._window) for i in range(6)]
        self._sum_sq = [sum(v[i] * v[i] for _, v in self._window) for i in range(6)]
        self._span_s = sum(dt for dt, _ in self._window)
