"""The column reader (gateway/outputs/recording_columns.py): CSV v1 and MCAP give the same columns
as the checking reader; bad rows raise naming their line, or are skipped and told."""

import math

import numpy as np
import pytest

from gateway.cli.export import run_export
from gateway.outputs.csv_recording import HEADER, CsvRecorder, RecordingError, read_recording
from gateway.outputs.recording_columns import column_blocks, read_columns
from gateway.sources.simulator import Simulator


def _recording(path, seconds=3.0, q=None):
    with CsvRecorder(path) as rec:
        for s in Simulator("bumps", 100.0, seed=4).samples(seconds):
            rec.write(s, q)
    return path


def _as_rows(cols):
    return [(float(t), *a, *g, *m, *q) for t, a, g, m, q in
            zip(cols.t_s, cols.accel_mps2, cols.gyro_radps, cols.mag_uT, cols.quat)]


def _expected(path):
    nan3, nan4 = (math.nan,) * 3, (math.nan,) * 4
    return [(s.t_s, *s.accel_mps2, *s.gyro_radps, *(s.mag_uT or nan3), *(q or nan4)) for s, q in read_recording(path)]


def _same(a, b):
    return np.array_equal(np.array(a, dtype=float), np.array(b, dtype=float), equal_nan=True)


@pytest.mark.parametrize("q", [None, (1.0, 0.0, 0.0, 0.0)])
def test_csv_columns_are_the_checking_readers_rows(tmp_path, q):
    path = _recording(tmp_path / "r.csv", q=q)
    with open(path, "a") as f:
        f.write("3.0,0,0,9")  # a last line cut short by a kill: skipped
    cols = read_columns(path)
    assert cols.format == "csv" and len(cols) == 300
    assert _same(_as_rows(cols), _expected(path))
    blocks = list(column_blocks(path))
    assert all(b.shape[1] == 14 for b in blocks)
    assert _same(np.concatenate(blocks), _as_rows(cols))


def test_mcap_columns_are_the_csv_it_was_exported_from(tmp_path):
    path = _recording(tmp_path / "r.csv")
    assert run_export([str(path), "-o", str(tmp_path / "r.mcap")]) == 0
    cols = read_columns(tmp_path / "r.mcap")
    csv = read_columns(path)
    assert cols.format == "mcap" and cols.topic == "/imu" and cols.ours and len(cols) == len(csv)
    assert (cols.t_s == csv.t_s).all() and (cols.accel_mps2 == csv.accel_mps2).all()
    assert (cols.gyro_radps == csv.gyro_radps).all()
    assert np.allclose(cols.mag_uT, csv.mag_uT, rtol=1e-15, atol=0, equal_nan=True)
    assert _same(np.concatenate(list(column_blocks(tmp_path / "r.mcap"))), _as_rows(cols))


ROW = "0.{i:02d},0,0,9.8,0,0,0,20,0,-40,,,,\n"


@pytest.mark.parametrize("bad, why", [
    ("0.50,0,0,oops,0,0,0,20,0,-40,,,,\n", "column az: not a number"),
    ("0.50,0,0,9.8,0,0,0,20,0,-40,1,,,,\n", "expected 14 columns, got 15"),
    # lines of 16 and 12 columns: as many commas as two rows of 14
    ("0.50,0,0,9.8,0,0,0,20,0,-40,1,2,,,,\n0.51,0,0,9.8,0,0,0,20,,,,\n", "expected 14 columns, got 16"),
    ("0.05,0,0,9.8,0,0,0,20,0,-40,,,,\n", "time goes backwards"),
    ("0.50,0,0,nan,0,0,0,20,0,-40,,,,\n", "column az"),
    ("0.50,0,0,1e999,0,0,0,20,0,-40,,,,\n", "column az: not finite"),
    ("0.50,0,0,1e999,0,0,0,20,0,-40,1,0,0,0\n", "column az: not finite"),
])
def test_a_bad_row_raises_naming_its_line_or_is_skipped_and_told(tmp_path, bad, why):
    path = tmp_path / "bad.csv"
    path.write_text(HEADER + "\n" + "".join(ROW.format(i=i) for i in range(10, 20)) + bad
                    + "".join(ROW.format(i=i) for i in range(60, 70)))
    with pytest.raises(RecordingError, match=f"bad.csv:12: {why}"):
        read_columns(path)
    told = []
    cols = read_columns(path, on_bad_row=told.append)
    assert f"bad.csv:12: {why}" in str(told[0])
    assert len(cols) == 20 + bad.count("\n") - len(told)
    assert list(cols.t_s[:10]) == [i / 100 for i in range(10, 20)] and cols.t_s[-1] == 0.69


def test_bad_rows_scattered_over_blocks_give_the_checking_readers_rows(tmp_path):
    """A block numpy refuses is halved until the checking reader reads only the lines near a bad
    row: the rows are the same as the checking reader's, the bad ones told with their lines."""
    from gateway.outputs.csv_recording import BLOCK_BYTES
    path = _recording(tmp_path / "r.csv", seconds=60.0, q=(1.0, 0.0, 0.0, 0.0))  # ~6,000 rows
    lines = path.read_text().splitlines(keepends=True)
    for i in (5, 777, 2048, 4095, 5999):
        lines[i] = lines[i].replace(",", ",x", 1)
    lines.insert(3001, "\n")  # a blank line: skipped
    path.write_text("".join(lines))
    told = []
    cols = read_columns(path, on_bad_row=told.append)
    assert [str(e).split(":")[1] for e in told] == ["6", "778", "2049", "4097", "6001"]
    assert _same(_as_rows(cols), _expected_lenient(path))
    small = list(column_blocks(path, on_bad_row=lambda e: None))
    assert _same(np.concatenate(small), _as_rows(cols)) and path.stat().st_size < 2 * BLOCK_BYTES


def _expected_lenient(path):
    nan3, nan4 = (math.nan,) * 3, (math.nan,) * 4
    return [(s.t_s, *s.accel_mps2, *s.gyro_radps, *(s.mag_uT or nan3), *(q or nan4))
            for s, q in read_recording(path, on_bad_row=lambda e: None)]
