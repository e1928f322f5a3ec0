"""pyarrow's fast path of CSV v1 (`csv_arrow.py`) against the numpy/repr path it replaced, which stays
the oracle: the same floats bit for bit from the same recordings (NaN cells, empty q columns, rows
without a magnetometer), the same bad rows named in the same one line, and files written through
pyarrow read back bit-identical by our reader and by a plain float() per cell (an older reader)."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest

from gateway.outputs import csv_recording
from gateway.outputs.csv_arrow import parse_lines, write_rows
from gateway.outputs.csv_recording import HEADER, CsvRecorder, RecordingError, read_blocks, read_table, write_repr
from gateway.sources.simulator import Simulator


def _bits(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def _read(path, parser, block_bytes=4096):
    """Every block and every bad row's message, with `parser` as the fast parse."""
    saved = csv_recording._FAST_PARSER
    csv_recording._FAST_PARSER = parser
    bad: list[str] = []
    try:
        blocks = list(read_blocks(path, block_bytes=block_bytes, on_bad_row=lambda exc: bad.append(str(exc))))
    finally:
        csv_recording._FAST_PARSER = saved
    return (np.concatenate(blocks) if blocks else np.empty((0, 14))), bad


def _recording(path, seconds=6.0, q_every=0):
    """A simulated recording: rows without a magnetometer reading now and then, q on every
    `q_every`-th row (0: a sensor recording, its q cells all empty)."""
    rng = np.random.default_rng(5)
    with CsvRecorder(path) as rec:
        for i, s in enumerate(Simulator("motion", 400.0, seed=3).samples(seconds)):
            if i % 37 == 5:
                s = type(s)(t_s=s.t_s, accel_mps2=s.accel_mps2, gyro_radps=s.gyro_radps, mag_uT=None)
            q = None
            if q_every and i % q_every == 0:
                v = rng.normal(size=4)
                q = tuple((v / np.linalg.norm(v)).tolist())
            rec.write(s, q)


def _same(a, b) -> bool:
    return a.shape == b.shape and np.array_equal(_bits(a), _bits(b))


@pytest.mark.parametrize("q_every", [0, 1, 3], ids=["sensor", "dashboard", "q-on-some-rows"])
def test_pyarrow_reads_the_floats_numpy_reads(tmp_path, q_every):
    path = tmp_path / "r.csv"
    _recording(path, q_every=q_every)
    ours, bad = _read(path, parse_lines)
    oracle, bad_oracle = _read(path, csv_recording._numpy_lines)
    assert len(ours) == 2400 and bad == bad_oracle == []
    assert _same(ours, oracle)
    assert np.isnan(ours[:, 10:]).all() == (q_every == 0) and np.isnan(ours[5::37, 7:10]).all()


BAD_ROWS = [
    "abc,1,2,3,4,5,6,7,8,9,,,,",  # not a number
    "{t},1,2,3,4,5,6,7,8,9,,,",  # a cell short
    "{t},1,2,3,4,5,6,7,8,9,,,,,",  # a cell over
    "{t},1,,3,4,5,6,7,8,9,,,,",  # a group partly empty
    "{t},nan,2,3,4,5,6,7,8,9,,,,",  # numpy's and pyarrow's NaN, no number for us
    "{t},1e999,2,3,4,5,6,7,8,9,,,,",  # overflows to inf
    '{t},"1",2,3,4,5,6,7,8,9,,,,',  # a quote
    "{t},1_0,2,3,4,5,6,7,8,9,,,,",  # float() takes it, pyarrow does not
    "{t}, 1.5,2,3,4,5,6,7,8,9,,,,",  # a space
    "0.001,1,2,3,4,5,6,7,8,9,,,,",  # time goes back
    "{t},,,,,,,7,8,9,,,,",  # neither sensor values nor q
    "{t},1,2,3,4,5,6,7,8,9,1,0,0,0\r",  # CRLF
    "{t},1,2,3,4,5,6,7,8,9,+1,.5,1.,-0",  # forms both take
    "",  # a blank line
]


def test_bad_rows_are_named_as_the_checking_reader_names_them(tmp_path):
    path = tmp_path / "bad.csv"
    _recording(path, seconds=3.0)
    lines = path.read_text().splitlines()
    t_end = float(lines[-1].split(",")[0])
    for k, row in enumerate(BAD_ROWS):  # spread through the file: each in a block of its own or shared
        at = 40 + k * 70
        lines.insert(at, row.format(t=repr(float(lines[at - 1].split(",")[0]))))
    lines.append(f"{t_end + 1},1,2,3,4,5,6,7,8,9,,,")  # a last bad row
    path.write_text("\n".join(lines) + "\n")
    for block_bytes in (4096, 1 << 20):
        ours, bad = _read(path, parse_lines, block_bytes)
        oracle, bad_oracle = _read(path, csv_recording._numpy_lines, block_bytes)
        assert _same(ours, oracle) and bad == bad_oracle
        assert len(bad) == 10 and all(m.startswith(f"{path}:") and "\n" not in m for m in bad)
    with pytest.raises(RecordingError, match=r":41: column t: not a number: 'abc'"):
        read_table(path)


def test_a_file_that_is_no_recording_still_gets_one_line(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text(HEADER + "\n" + "1,2,3\n" * 10)
    with pytest.raises(RecordingError, match=r"x.csv:2: expected 14 columns, got 3$"):
        read_table(path)


def test_parse_lines_refuses_what_is_not_numbers():
    assert parse_lines(b"1,2\n3,x\n", 2, 2) is None
    assert parse_lines(b"1,2\n3\n", 2, 2) is None
    assert _same(parse_lines(b"1,\n-0,4\n", 2, 2), np.array([[1.0, np.nan], [-0.0, 4.0]]))


HARD = [0.0, -0.0, 5e-324, -2.2250738585072014e-308, 1e-300, 1.7976931348623157e308, 0.1, 1 / 3, -2 / 3, 1e16,
        123456789012345678.0, 1e-05, 0.00012345678901234567, 9.80665, 1e21, 1e-7, 2.0 ** 60, 3.0, -7.0]


def test_write_rows_reads_back_bit_identical_by_our_reader_and_by_float(tmp_path):
    rng = np.random.default_rng(8)
    table = rng.normal(size=(3000, 14)) * 10.0 ** rng.integers(-9, 9, size=(3000, 14))
    table[:len(HARD), 3] = HARD
    table[:, 0] = np.cumsum(rng.random(3000))  # time goes on
    table[:, 5] = np.round(table[:, 5])  # integer-valued floats: "3", "-0"
    table[::4, 7:10] = np.nan  # no magnetometer reading
    table[1::3, 10:14] = np.nan  # no orientation
    texts = {}
    for name, write in (("pyarrow", write_rows), ("repr", write_repr)):
        out = io.StringIO()
        write(out, table)
        texts[name] = out.getvalue()
        path = tmp_path / f"{name}.csv"
        path.write_text(HEADER + "\n" + texts[name])
        for parser in (parse_lines, csv_recording._numpy_lines):
            back, bad = _read(path, parser)
            assert bad == [] and _same(back, table)
        rows = [line.split(",") for line in texts[name].splitlines()]
        back = np.array([[float(c) if c else np.nan for c in row] for row in rows])  # an older reader
        assert _same(back, table)
    assert texts["pyarrow"].splitlines()[1].split(",")[10:] == ["", "", "", ""]
    assert '"' not in texts["pyarrow"] and "nan" not in texts["pyarrow"]


@pytest.mark.parametrize("cell", [".", "-.", "e5", "1e5e5", "--1", "+-1", "1.2.3", " ", "\t1", "1 2", "00012",
                                  "1e-400", "-1e-400", "1E5", "+1", ".5", "1.", "-0", "0." + "1" * 40, "1_0"])
def test_pyarrow_takes_a_cell_only_as_float_takes_it(cell):
    """A cell pyarrow parses is the float() of it, bit for bit; one it refuses goes to the checking reader."""
    got = parse_lines(f"{cell},1\n".encode(), 2, 1)
    try:
        want = float(cell) if cell.strip() else math.nan
    except ValueError:
        want = None
    if got is not None:
        assert want is not None and _same(got[0, :1], np.array([want]))
