"""Mounting: how the board sits on the object, and a heading offset.

Alignment
---------
The board can be fixed to the object in any of the 24 axis alignments: the proper rotations whose
matrices are signed permutations (every entry 0 or +-1, determinant +1).

Naming: three signed board axes, e.g. ``"+y-x+z"``. Read it as "the object's x axis is the board's
+y axis, the object's y axis is the board's -x axis, the object's z axis is the board's +z axis".
``"+x+y+z"`` is the identity (board frame = object frame). Row i of the matrix R is the board axis
named at position i, so a board-frame vector becomes an object-frame vector by

    v_object = R v_board            (v_object[i] = sign_i * v_board[axis_i])

A name whose matrix has determinant -1 (a mirror, e.g. ``"+y+x+z"``) is refused.

Heading offset
--------------
``heading_offset_deg`` turns the fused orientation about the world Up axis (ENU z):
``q_reported = yaw(heading_offset) (x) q``: the reported yaw grows by the offset (positive
counter-clockwise seen from above). It applies to the orientation, not to the sensor vectors.

For a source that sends fused board orientations q_board (sensor -> world), the object's
orientation is ``q_object = q_board (x) conj(q_R)``, with q_R the quaternion of R
(v_world = q_board v_board = q_board R^T v_object).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .errors import CalibrationError

_AXES = "xyz"


def determinant(m) -> float:
    """Determinant of a 3x3 matrix (rows); the one place the calibration code computes it."""
    return float(np.linalg.det(np.asarray(m, dtype=float)))


def _build() -> dict[str, tuple[tuple[int, int, int], ...]]:
    out = {}
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            rows = []
            for i in range(3):
                row = [0, 0, 0]
                row[perm[i]] = signs[i]
                rows.append(tuple(row))
            if round(determinant(rows)) == 1:
                name = "".join(("+" if s > 0 else "-") + _AXES[p] for p, s in zip(perm, signs))
                out[name] = tuple(rows)
    return out


ALIGNMENTS: dict[str, tuple[tuple[int, int, int], ...]] = _build()
"""The 24 alignments: name -> 3x3 matrix R (tuple of rows), v_object = R v_board."""
IDENTITY = "+x+y+z"


def alignment_matrix(name: str) -> tuple[tuple[int, int, int], ...]:
    """R for a name like "+y-x+z" (a leading "+" may be left out: "x-zy" = "+x-z+y")."""
    canonical = normalize_name(name)
    return ALIGNMENTS[canonical]


def normalize_name(name: str) -> str:
    text = str(name).strip().lower().replace(" ", "")
    out, i = [], 0
    while i < len(text):
        sign = "+"
        if text[i] in "+-":
            sign = text[i]
            i += 1
        if i >= len(text) or text[i] not in _AXES:
            raise CalibrationError(f"mounting alignment {name!r}: write three signed axes, e.g. +x+y+z or +y-x+z")
        out.append(sign + text[i])
        i += 1
    canonical = "".join(out)
    if len(out) != 3 or len({a[1] for a in out}) != 3:
        raise CalibrationError(f"mounting alignment {name!r}: name each of x, y, z once, e.g. +y-x+z")
    if canonical not in ALIGNMENTS:
        raise CalibrationError(f"mounting alignment {name!r} is a mirror image (determinant -1), not a rotation; "
                               "flip the sign of one axis")
    return canonical


def alignment_name(matrix) -> str:
    """The name of a signed permutation matrix with determinant +1 (CalibrationError otherwise)."""
    try:
        values = tuple(tuple(float(v) for v in row) for row in matrix)
        if len(values) != 3 or any(len(r) != 3 for r in values):
            raise ValueError
        if not all(min(abs(v - k) for k in (-1.0, 0.0, 1.0)) <= 1e-9 for row in values for v in row):
            raise ValueError  # (inf and NaN too: int(round(inf)) raised OverflowError)
        rows = tuple(tuple(int(round(v)) for v in row) for row in values)
    except (TypeError, ValueError):
        raise CalibrationError("mounting alignment matrix must be 3x3 with entries 0, 1 or -1") from None
    for name, m in ALIGNMENTS.items():
        if m == rows:
            return name
    raise CalibrationError(f"mounting alignment matrix {[list(r) for r in rows]} is not one of the 24 axis "
                           "alignments (a signed permutation with determinant +1)")


def matrix_to_quaternion(m) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation matrix (rows), for v' = m v."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m
    tr = m00 + m11 + m22
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s)
    elif m00 > m11 and m00 > m22:
        s = math.sqrt(1.0 + m00 - m11 - m22) * 2
        q = ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    elif m11 > m22:
        s = math.sqrt(1.0 + m11 - m00 - m22) * 2
        q = ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    else:
        s = math.sqrt(1.0 + m22 - m00 - m11) * 2
        q = ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)
    if q[0] < 0:
        q = tuple(-v for v in q)
    return q


def parse_heading_offset(value) -> float:
    try:
        deg = float(value)
    except (TypeError, ValueError):
        raise CalibrationError(f"heading offset must be a number of degrees, got {value!r}") from None
    if not math.isfinite(deg):
        raise CalibrationError(f"heading offset must be finite, got {value!r}")
    return (deg + 180.0) % 360.0 - 180.0 if not -180.0 <= deg <= 180.0 else deg
