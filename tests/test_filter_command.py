"""`python -m gateway filter` and the exact CSV it writes: every float read back bit for bit (across
the blocks it is formatted in), the same orientation as the filter's batch run on the same columns."""

from __future__ import annotations

import io

import numpy as np

from gateway.cli.filter import BLOCK_ROWS, run_filter
from gateway.filters import make_filter
import pytest

from gateway.outputs.csv_recording import CsvRecorder, write_exact, write_repr
from gateway.outputs.recording_columns import read_columns
from gateway.sources.simulator import Simulator

HARD = [0.0, -0.0, 5e-324, -2.2250738585072014e-308, 1e-300, 1.7976931348623157e308, 0.1, 1 / 3, -2 / 3,
        1e16, 123456789012345678.0, 1e-05, 0.00012345678901234567, 2.0 ** -1074 * 3, 9.80665, np.nextafter(1.0, 2.0)]


def _bits(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float64).view(np.uint64)


def _digits(cell: str) -> str:
    """A float's text reduced to its significant digits ("-1.25e-05" and "-0.0000125": "125")."""
    mantissa = cell.lstrip("+-").lower().split("e")[0].replace(".", "")
    return mantissa.strip("0") or "0"


@pytest.mark.parametrize("write", [write_exact, write_repr], ids=["pyarrow", "repr"])
def test_write_exact_reads_back_the_very_floats_and_nan_as_empty(write):
    rng = np.random.default_rng(11)
    table = np.concatenate([np.array(HARD * 4).reshape(-1, 4),
                            rng.normal(size=(5000, 4)) * 10.0 ** rng.integers(-12, 12, size=(5000, 4))])
    # a quantized sensor's column: few distinct values (each formatted once), 0.0 and -0.0 among them
    quantized = rng.integers(-40, 40, size=len(table)) * 0.00980665
    quantized[::5], quantized[1::5] = 0.0, -0.0
    table = np.column_stack([table, quantized, np.where(quantized > 0.2, np.nan, quantized)])
    table[3, 2] = table[7] = np.nan
    out = io.StringIO()
    write(out, table, block_rows=1000)
    lines = out.getvalue().splitlines()
    assert len(lines) == len(table)
    assert lines[7] == ",,,,," and lines[3].split(",")[2] == ""
    assert [line.split(",")[4] for line in lines[:2]] == (["0.0", "-0.0"] if write is write_repr else ["0", "-0"])
    back = np.array([[float(c) if c else np.nan for c in line.split(",")] for line in lines])
    assert np.array_equal(_bits(np.nan_to_num(back, nan=7.0)), _bits(np.nan_to_num(table, nan=7.0)))
    assert np.array_equal(np.isnan(back), np.isnan(table))
    cells = [line.split(",") for line in lines]
    assert [_digits(c) for row in cells for c in row if c] == [  # the shortest form: repr's digits
        _digits(repr(v)) for v in table.ravel().tolist() if v == v]
    if write is write_repr:
        assert [row[0] for row in cells[:4]] == [repr(v) for v in table[:4, 0].tolist()]


def test_filter_csv_to_csv_writes_the_batch_orientation_bit_for_bit(tmp_path):
    src = tmp_path / "in.csv"
    with CsvRecorder(src) as rec:
        for s in Simulator("motion", 400.0, seed=2).samples(2.5 * BLOCK_ROWS / 400):
            rec.write(s, None)
    out = tmp_path / "q.csv"
    assert run_filter([str(src), "-o", str(out), "--filter", "vqf"]) == 0
    cols = read_columns(src)
    q = np.asarray(make_filter("vqf").run_batch(cols.t_s, cols.gyro_radps, cols.accel_mps2, cols.mag_uT))
    lines = out.read_text().splitlines()
    assert lines[0] == "t,qw,qx,qy,qz" and len(lines) == len(cols) + 1 > 2 * BLOCK_ROWS
    back = np.array([[float(c) for c in line.split(",")] for line in lines[1:]])
    assert np.array_equal(_bits(back[:, 0]), _bits(cols.t_s)) and np.array_equal(_bits(back[:, 1:]), _bits(q))


def test_filter_to_mcap_keeps_the_recordings_markers(tmp_path):
    from gateway.outputs.markers import Marker, read_markers, write_sidecar

    src = tmp_path / "in.csv"
    with CsvRecorder(src) as rec:
        for s in Simulator("motion", 400.0, seed=2).samples(2.0):
            rec.write(s, None)
    marks = [Marker("tap", 1.0, 1.0, None)]
    write_sidecar(src, marks)
    assert run_filter([str(src), "-o", str(tmp_path / "f.mcap")]) == 0
    assert read_markers(tmp_path / "f.mcap").markers == marks
