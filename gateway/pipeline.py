"""Turns source samples into wire messages: filter (if the source sends raw sensors), tare, Euler
angles, sequence numbers; records what came in. One Pipeline per source."""

from __future__ import annotations

import math
from typing import Any

from .filters import OrientationFilter
from .quaternion import IDENTITY, from_accel, multiply, normalize, to_euler_deg, yaw_rad, yaw_rotation
from .recording import CsvRecorder
from .sample import ImuSample, Quaternion


def _vec(v, digits: int):
    return None if v is None else [round(v[0], digits), round(v[1], digits), round(v[2], digits)]


class Pipeline:
    def __init__(self, orientation_filter: OrientationFilter, recorder: CsvRecorder | None = None) -> None:
        self.filter = orientation_filter
        self.recorder = recorder
        self.tare_yaw_rad = 0.0
        self.q: Quaternion = IDENTITY  # the latest orientation, before tare
        self.samples = 0
        self.next_seq = 0  # the seq of the next sample (a tare applies from there on)
        self.fused_upstream = False  # the last sample came already fused (no filter ran)

    def process(self, sample: ImuSample, rx: float) -> dict[str, Any]:
        """One sample in, one `sample` message (a dict ready for JSON) out."""
        if sample.has_raw:
            q = self.filter.update(sample.t_s, sample.gyro_radps, sample.accel_mps2, sample.mag_uT)
            self.fused_upstream = False
        elif sample.quat is not None:
            q = normalize(sample.quat)
            self.fused_upstream = True
        elif sample.accel_mps2 is not None and any(sample.accel_mps2):
            q = from_accel(sample.accel_mps2)  # no gyro (not found, or failing): tilt from gravity alone
        else:
            q = self.q  # nothing to tell the orientation by (no accel): hold the last one
        self.q = q
        if self.recorder is not None:
            self.recorder.write(sample, q)
        seq = sample.seq if sample.seq is not None else self.next_seq
        self.next_seq = seq + 1
        self.samples += 1
        if self.tare_yaw_rad:
            q = normalize(multiply(yaw_rotation(-self.tare_yaw_rad), q))
        roll, pitch, yaw = to_euler_deg(q)
        return {
            "type": "sample",
            "seq": seq,
            "t": round(sample.t_s, 6),
            "rx": round(rx, 6),
            "q": {"w": round(q[0], 6), "x": round(q[1], 6), "y": round(q[2], 6), "z": round(q[3], 6)},
            "euler_deg": {"roll": round(roll, 3), "pitch": round(pitch, 3), "yaw": round(yaw, 3)},
            "accel_mps2": _vec(sample.accel_mps2, 4),
            "gyro_radps": _vec(sample.gyro_radps, 6),
            "mag_uT": _vec(sample.mag_uT, 3),
        }

    def tare(self) -> float:
        """Zero the heading at the current orientation; returns the offset in degrees."""
        self.tare_yaw_rad = yaw_rad(self.q)
        return self.tare_yaw_deg

    def untare(self) -> None:
        self.tare_yaw_rad = 0.0

    @property
    def tare_yaw_deg(self) -> float:
        return math.degrees(self.tare_yaw_rad)

    def describe_filter(self) -> dict[str, Any] | None:
        return None if self.fused_upstream else self.filter.describe()
