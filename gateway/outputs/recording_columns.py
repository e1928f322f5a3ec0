"""Any recording (CSV v1, or an MCAP's IMU topic) read as columns: the one reading API of `filter`,
`export` and the tools that work on whole recordings.

    cols = read_columns(path, topic=None)       # the whole recording: N rows
    cols.t_s, cols.accel_mps2, cols.gyro_radps, cols.mag_uT, cols.quat   # N, N x 3, N x 3, N x 3, N x 4
    for block in column_blocks(path, topic):    # k x 14 float64 (t, a, g, m, q), in order
        ...

NaN marks an empty cell or an absent value (no magnetometer reading, no orientation, a field an
MCAP marks unknown). Both readers check what they read: a CSV row that is malformed, or whose
time is not finite or goes back, raises RecordingError naming its line (with `on_bad_row`, the
error goes to it and the row is skipped); an MCAP is read by `mcap_reader.read_imu` (log-time order,
bounded chunks, rows no sensor could give refused and counted in `notes`). Values beyond the
sensors' limits in a CSV are left to the caller (`gateway.sample.first_bad_row`).

`column_blocks` reads a block at a time (bounded memory): a CSV's lines; an MCAP's chunks (two walks
through the file, `mcap_blocks.py`; a file whose chunks are out of order or whose stamps go back is
read whole and handed out in blocks).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .csv_recording import BLOCK_BYTES, RecordingError, read_blocks, read_table

def is_mcap(path: str | os.PathLike) -> bool:
    return Path(path).suffix.lower() == ".mcap"


@dataclass(frozen=True)
class RecordingColumns:
    """A whole recording as columns (N rows); NaN marks an absent value."""

    t_s: np.ndarray  # N, s (sensor time; an MCAP: header stamps, else log times)
    accel_mps2: np.ndarray  # N x 3
    gyro_radps: np.ndarray  # N x 3
    mag_uT: np.ndarray  # N x 3
    quat: np.ndarray  # N x 4 (w, x, y, z): the recorded orientation
    format: str  # "csv" | "mcap"
    topic: str | None = None  # the MCAP's IMU topic read
    notes: tuple[str, ...] = field(default=())  # what the reader skipped or noticed, one line each
    ours: bool = True  # written by imuscope (an MCAP from elsewhere: False)

    def __len__(self) -> int:
        return len(self.t_s)

    def table(self, lo: int = 0, hi: int | None = None) -> np.ndarray:
        """Rows [lo, hi) as one k x 14 array (t, a, g, m, q), a copy."""
        hi = len(self) if hi is None else hi
        return np.column_stack([self.t_s[lo:hi], self.accel_mps2[lo:hi], self.gyro_radps[lo:hi],
                                self.mag_uT[lo:hi], self.quat[lo:hi]])


def read_columns(path: str | os.PathLike, topic: str | None = None,
                 on_bad_row: Callable[[RecordingError], None] | None = None) -> RecordingColumns:
    """The recording at `path` (its format from the extension: .mcap, else CSV v1) as columns.
    `topic`: an MCAP's sensor_msgs/msg/Imu topic (None: the only one, else /imu, else the first).
    Raises RecordingError (one line naming the file, and the line for a CSV)."""
    if is_mcap(path):
        from .mcap_reader import read_imu
        imu = read_imu(path, topic)
        return RecordingColumns(imu.t_s, imu.accel_mps2, imu.gyro_radps, imu.mag_uT, imu.quat, "mcap",
                                topic=imu.topic, notes=tuple(imu.notes), ours=imu.ours)
    table = read_table(path, on_bad_row=on_bad_row)
    return RecordingColumns(table[:, 0], table[:, 1:4], table[:, 4:7], table[:, 7:10], table[:, 10:14], "csv")


def column_blocks(path: str | os.PathLike, topic: str | None = None,
                  on_bad_row: Callable[[RecordingError], None] | None = None,
                  on_notes: Callable[[list[str]], None] | None = None,
                  block_bytes: int = BLOCK_BYTES) -> Iterator[np.ndarray]:
    """The recording as k x 14 blocks (t, a, g, m, q), in order, in bounded memory. A CSV's header is
    checked at the first `next()`; an MCAP (`mcap_blocks.imu_blocks`: the rows and notes of
    `read_imu`, a chunk at a time) raises its errors there too, and its notes go to `on_notes` after
    its last block. `block_bytes`: a CSV's bytes of lines a block (smaller: a lower peak)."""
    if not is_mcap(path):
        yield from read_blocks(path, block_bytes, on_bad_row=on_bad_row)
        return
    from .mcap_blocks import imu_blocks
    yield from imu_blocks(path, topic, on_notes=on_notes)
