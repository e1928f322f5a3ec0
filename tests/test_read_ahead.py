"""gateway/read_ahead.py: items in order, an error raised where it happened, bounded, stoppable;
and `gateway export` through it: a bad row far into a CSV is one line naming it, nothing written."""

from __future__ import annotations

import threading

import pytest

from gateway.cli.export import run_export
from gateway.read_ahead import ReadAhead


def test_items_come_in_order_then_the_end_stays_the_end():
    with ReadAhead(iter(range(1000)), depth=3) as items:
        assert list(items) == list(range(1000))
        with pytest.raises(StopIteration):
            next(items)


def test_an_error_comes_out_after_the_items_before_it():
    def items():
        yield 1
        yield 2
        raise ValueError("bad row 3")
    got = []
    with ReadAhead(items()) as ahead, pytest.raises(ValueError, match="bad row 3"):
        for item in ahead:
            got.append(item)
    assert got == [1, 2]


def test_it_holds_at_most_depth_items_and_close_stops_it():
    made = []

    def items():
        for i in range(100):
            made.append(i)
            yield i
    ahead = ReadAhead(items(), depth=2)
    assert next(ahead) == 0
    waited = threading.Event()
    for _ in range(500):  # until the worker has filled the queue (it then waits for room)
        if ahead._queue.full():
            break
        waited.wait(0.01)
    assert ahead._queue.full() and len(made) <= 4  # 0 taken, 2 queued, at most one more in hand
    ahead.close()
    assert not ahead._worker.is_alive() and len(made) <= 4


def test_export_names_a_bad_row_far_into_the_csv_and_writes_nothing(tmp_path, capsys):
    src = tmp_path / "long.csv"
    rows = [f"{i / 400},0.1,0.2,9.8,0.01,0.02,0.03,20.0,-4.0,-40.0,1,0,0,0" for i in range(20000)]
    rows[15000] = rows[15000].replace("9.8", "x")  # past the first blocks (~1 MiB of lines in)
    src.write_text("t,ax,ay,az,gx,gy,gz,mx,my,mz,qw,qx,qy,qz\n" + "\n".join(rows) + "\n")
    assert run_export([str(src), "-o", str(tmp_path / "long.mcap")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "long.csv:15002: column az" in err[0]
    assert not (tmp_path / "long.mcap").exists() and not (tmp_path / "long.mcap.partial").exists()
