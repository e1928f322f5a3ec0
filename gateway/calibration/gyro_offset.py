"""Gyro zero-rate offset, estimated live whenever the sensor is at rest (start-up included).

`GyroOffsetEstimator.update(sample)` feeds raw samples (board frame, before any calibration) to
a `RestDetector` (1 s window; see gateway/filters/rest_detector.py). When rest begins, the estimate is
the detector's 1 s window mean; once the rest period has as many samples of its own, it is the
mean of the samples since rest was detected (the window may still hold the slow end of a
movement), over the whole rest period, so its noise falls as 1/sqrt(n). When motion starts the
last estimate is kept. `offset_radps` is None until the first rest is detected.
"""

from __future__ import annotations

from ..filters.rest_detector import RestDetector, RestParams
from ..sample import ImuSample, Vector3


class GyroOffsetEstimator:
    def __init__(self, params: RestParams = RestParams(), nominal_rate_hz: float = 100.0) -> None:
        self.detector = RestDetector(params)
        self._nominal_dt = 1.0 / nominal_rate_hz
        self._last_t: float | None = None
        self._sum = [0.0, 0.0, 0.0]
        self._n = 0
        self._window_n = 0
        self.offset_radps: Vector3 | None = None
        self.rest_s = 0.0  # length of the current (or last) rest period that fed the estimate
        self.rest_periods = 0  # how many rest periods have updated the estimate
        self.at_rest = False

    def update(self, sample: ImuSample) -> bool:
        """Feeds one raw sample; True while at rest (the estimate is being updated)."""
        if sample.gyro_radps is None or sample.accel_mps2 is None:
            return self.at_rest
        dt = self._nominal_dt if self._last_t is None else max(0.0, sample.t_s - self._last_t)
        self._last_t = sample.t_s
        was = self.at_rest
        self.at_rest = self.detector.update(dt, sample.gyro_radps, sample.accel_mps2)
        if not self.at_rest:
            return False
        g = sample.gyro_radps
        if not was:
            # a new rest period: the detector's window mean stands in until this period has as
            # many samples of its own (the window may still hold the slow end of a movement)
            self._window_n = max(1, len(self.detector._window))
            self._window_mean = self.detector.gyro_mean_radps
            self._sum = [0.0, 0.0, 0.0]
            self._n = 0
            self.rest_s = self.detector._span_s
            self.rest_periods += 1
        self._sum[0] += g[0]
        self._sum[1] += g[1]
        self._sum[2] += g[2]
        self._n += 1
        if was:
            self.rest_s += dt
        n = self._n
        if n >= self._window_n:
            self.offset_radps = (self._sum[0] / n, self._sum[1] / n, self._sum[2] / n)
        else:
            self.offset_radps = self._window_mean
        return True

    def report(self) -> dict:
        return {
            "at_rest": self.at_rest,
            "offset_radps": None if self.offset_radps is None else list(self.offset_radps),
            "rest_s": round(self.rest_s, 3),
            "rest_periods": self.rest_periods,
        }
