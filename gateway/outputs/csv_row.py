"""The cells of one sample row in CSV text: `t,ax,ay,az,gx,gy,gz[,mx,my,mz]` in SI units.

One parser for the columns that recording CSV v1 (`recording.py`) and the CSV text on a serial line
(`decoders/detect.py`) share: time in s, accelerometer m/s^2, gyro rad/s, magnetometer uT. A group of
three cells is all filled (finite numbers) or all empty (no reading). Anything else raises CellError,
whose message names the column; each caller adds where the row came from (or drops the row).
"""

from __future__ import annotations

import math

from ..errors import ImuscopeError

SENSOR_COLUMNS = ("t", "ax", "ay", "az", "gx", "gy", "gz", "mx", "my", "mz")

Vector = tuple[float, ...]


class CellError(ImuscopeError, ValueError):
    """A cell that is not what its column holds; the message names the column and shows the cell."""


def parse_number(cell: str, column: str) -> float:
    """A finite number, or CellError."""
    try:
        value = float(cell)
    except ValueError:
        raise CellError(f"column {column}: not a number: {cell[:40]!r}") from None
    if not math.isfinite(value):
        raise CellError(f"column {column}: not finite: {cell[:40]!r}")
    return value


def parse_vector(cells: list[str], columns: tuple[str, ...]) -> Vector | None:
    """The group's numbers, None if every cell is empty, CellError if only some are."""
    empty = [not c.strip() for c in cells]
    if all(empty):
        return None
    if any(empty):
        raise CellError(f"columns {','.join(columns)} must be all filled or all empty")
    return tuple(parse_number(c, n) for c, n in zip(cells, columns))


def parse_sensor_cells(cells: list[str]) -> tuple[float, Vector | None, Vector | None, Vector | None]:
    """(t_s, accel_mps2, gyro_radps, mag_uT) from the first 7 or 10 cells (mag None with 7)."""
    t = parse_number(cells[0], SENSOR_COLUMNS[0])
    accel = parse_vector(cells[1:4], SENSOR_COLUMNS[1:4])
    gyro = parse_vector(cells[4:7], SENSOR_COLUMNS[4:7])
    mag = parse_vector(cells[7:10], SENSOR_COLUMNS[7:10]) if len(cells) >= 10 else None
    return t, accel, gyro, mag
