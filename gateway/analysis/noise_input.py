"""The sensor columns a noise report is made of, read from a recording (the `noise` command's and the
dashboard's `GET /recordings/NAME/noise`) through the one reading API, `recording_columns.read_columns`
(CSV v1 or an MCAP's IMU topic)."""

from __future__ import annotations

import os


def read_sensors(path: str | os.PathLike, topic: str | None = None):
    """(t_s, {"gyro", "accel", "mag": (N, 3)}) from a CSV v1 or MCAP recording (`topic`: an MCAP's
    sensor_msgs/msg/Imu topic; None: the only one, else /imu). Raises RecordingError."""
    from ..outputs.recording_columns import read_columns
    rec = read_columns(path, topic)
    return rec.t_s, {"gyro": rec.gyro_radps, "accel": rec.accel_mps2, "mag": rec.mag_uT}
