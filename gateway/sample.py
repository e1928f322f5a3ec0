"""The one record that flows through the gateway: source -> filter -> hub.

Units are SI and in the field names: seconds, m/s^2, rad/s, microtesla.
Quaternions are (w, x, y, z) tuples, unit length, rotating sensor-frame vectors
into the ENU world frame (x east, y north, z up).
"""

from __future__ import annotations

from dataclasses import dataclass

Vector3 = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]  # w, x, y, z


@dataclass(frozen=True, slots=True)
class ImuSample:
    """One sample from a source.

    A raw source (simulator, CSV replay, binary firmware) fills the sensor fields;
    a source that sends an already fused orientation (the thesis firmware's
    `w x y z` lines) fills `quat` and leaves the sensor fields None.
    """

    t_s: float  # sensor time, seconds (device clock, or arrival time if the device sends none)
    accel_mps2: Vector3 | None = None
    gyro_radps: Vector3 | None = None
    mag_uT: Vector3 | None = None  # None: no magnetometer, or no new reading
    quat: Quaternion | None = None  # orientation already fused upstream (w, x, y, z)
    seq: int | None = None  # the source's own sequence number, if it has one

    @property
    def has_raw(self) -> bool:
        return self.accel_mps2 is not None and self.gyro_radps is not None
