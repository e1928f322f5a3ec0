"""A long recording plays from its first rows while the rest loads (sources/replay_loading.py): no
seek before the whole is there (said in one line), and the position is never a wrong one."""

import asyncio
import logging
import re
import threading
from pathlib import Path

import numpy as np
import pytest

from gateway.assemble import assemble_stream
from gateway.cli.export import run_export
from gateway.outputs.csv_recording import HEADER, BLOCK_BYTES, CsvRecorder, read_recording
from gateway.sample import ImuSample
from gateway.sources import replay_loading
from gateway.sources.replay import ReplaySource, load_replay_arrays
from gateway.sources.simulator import Simulator

from conftest import timeout_s


@pytest.fixture(scope="module")
def long_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("long") / "long.csv"
    with CsvRecorder(path) as rec:
        for s in Simulator("motion", 400.0, seed=2).samples(40.0):
            rec.write(s, None)
    assert path.stat().st_size > 2 * BLOCK_BYTES
    return path


class Gate:
    """Holds the loader thread at a point until `open()`."""

    def __init__(self) -> None:
        self.reached = threading.Event()
        self._open = threading.Event()

    def hold(self) -> None:
        self.reached.set()
        assert self._open.wait(timeout_s(30))

    def open(self) -> None:
        self._open.set()


def hold_loading_after_the_first_block(monkeypatch) -> Gate:
    """The replay's loader thread stops after its first block until the gate opens."""
    gate, real = Gate(), replay_loading.read_narrow_blocks

    def held_after_the_first_block(*args, **kwargs):
        for i, block in enumerate(real(*args, **kwargs)):
            yield block
            if i == 0:
                gate.hold()
    monkeypatch.setattr(replay_loading, "read_narrow_blocks", held_after_the_first_block)
    return gate


async def _samples(events, count: int, until=None) -> list[ImuSample]:
    out = []
    async with asyncio.timeout(timeout_s(20)):
        async for ev in events:
            if isinstance(ev, ImuSample):
                out.append(ev)
            if len(out) >= count and (until is None or until()):
                return out
    return out


async def test_a_long_csv_plays_before_it_is_loaded_and_seeks_once_it_is(long_csv, monkeypatch):
    gate = hold_loading_after_the_first_block(monkeypatch)
    rows = [s.t_s for s, _ in read_recording(long_csv)]
    source = ReplaySource(str(long_csv), speed=10.0)
    gateway = assemble_stream(source)
    events = source.events()
    seen = await _samples(events, 20)
    assert gate.reached.is_set() and source.arrays is None
    assert [s.t_s for s in seen] == rows[:20]  # the first rows, in order
    assert source.position()["end_s"] is None  # its end is not known yet
    control = gateway.controls["replay_control"]
    reply = control({"type": "replay_control", "action": "seek", "t_s": 30.0})
    assert reply["type"] == "error" and re.search(r"still loading its recording \(\d+% read\)", reply["detail"])
    assert control({"type": "replay_control", "action": "step"})["type"] == "error"
    paused = control({"type": "replay_control", "action": "pause"})  # the other controls work while it loads
    assert paused["type"] == "ack" and paused["timeline"]["state"] == "paused" and paused["timeline"]["end_s"] is None
    assert control({"type": "replay_control", "action": "speed", "speed": 10.0})["type"] == "ack"
    assert control({"type": "replay_control", "action": "play"})["timeline"]["state"] == "playing"
    with pytest.raises(ValueError, match=r"still loading its recording \(\d+% read\)"):
        source.seek(30.0)
    gate.open()
    seen += await _samples(events, 1, until=lambda: source.arrays is not None)
    assert len(source.arrays) == len(rows) and source.position()["end_s"] == rows[-1]
    assert [s.t_s for s in seen] == rows[:len(seen)]  # nothing skipped or played twice across the swap
    i = source.seek(30.0)
    assert rows[i] <= 30.0 < rows[i + 1]
    (after,) = await _samples(events, 1)
    assert after.t_s == rows[i]
    await events.aclose()


async def test_an_mcap_plays_its_first_rows_then_goes_on_in_the_whole_file(long_csv, tmp_path, monkeypatch):
    mcap = tmp_path / "long.mcap"
    assert run_export([str(long_csv), "-o", str(mcap)]) == 0
    monkeypatch.setattr(replay_loading, "PREFIX_FILE_BYTES", 0)
    monkeypatch.setattr(replay_loading, "PREFIX_ROWS", 200)
    gate, real = Gate(), replay_loading.imu_stream

    def held_before_the_whole(path, topic=None, **options):
        gate.hold()
        return real(path, topic, **options)
    monkeypatch.setattr(replay_loading, "imu_stream", held_before_the_whole)
    rows = [s.t_s for s, _ in read_recording(long_csv)]
    source = ReplaySource(str(mcap), speed=10.0)
    events = source.events()
    seen = await _samples(events, 30)
    assert gate.reached.is_set() and source.arrays is None
    gate.open()
    seen += await _samples(events, 1, until=lambda: source.arrays is not None)
    seen += await _samples(events, 10)
    assert len(source.arrays) == len(rows) and source.arrays.quat is None  # ours: raw rows, re-filtered
    assert [s.t_s for s in seen] == rows[:len(seen)]  # in order across the swap to the whole file
    whole = load_replay_arrays(mcap, on_reject=pytest.fail)  # (small: read whole at once)
    assert np.array_equal(source.arrays.t_s, whole.t_s) and np.array_equal(source.arrays.mag_uT, whole.mag_uT)
    assert np.array_equal(source.arrays.gyro_radps, whole.gyro_radps)
    await events.aclose()


async def test_a_foreign_mcap_with_orientation_streams_as_fused_rows(tmp_path, monkeypatch):
    from test_mcap_foreign import write_foreign
    path = tmp_path / "robot.mcap"
    write_foreign(path, n=3000, orientation=True, chunk_size=4096)
    whole = load_replay_arrays(path, on_reject=pytest.fail)
    monkeypatch.setattr(replay_loading, "PREFIX_FILE_BYTES", 0)
    monkeypatch.setattr(replay_loading, "PREFIX_ROWS", 100)
    streamed = load_replay_arrays(path, on_reject=pytest.fail)
    # every row plays the file's orientation; its raw values are kept (to re-filter them on request)
    assert whole.quat is not None and not np.isnan(whole.quat).any() and not np.isnan(whole.accel_mps2).any()
    for a, b in ((whole.t_s, streamed.t_s), (whole.accel_mps2, streamed.accel_mps2), (whole.quat, streamed.quat),
                 (whole.mag_uT, streamed.mag_uT), (whole.gyro_radps, streamed.gyro_radps)):
        assert np.array_equal(a, b, equal_nan=True)


def test_a_row_no_sensor_gives_is_skipped_counted_and_said_once(tmp_path, caplog):
    path = tmp_path / "bad.csv"
    good = "".join(f"{i / 400:.4f},0.1,0.2,9.8,0.01,0.02,0.03,20,0,-40,,,,\n" for i in range(2000))
    bad = "5.0,0.1,0.2,9.8,0.01,900,0.03,20,0,-40,,,,\n5.0025,0.1,0.2,9.8,0.01,0.02,0.03,20,0,-40,1,,,\n"
    later = "".join(f"{6 + i / 400:.4f},0.1,0.2,9.8,0.01,0.02,0.03,20,0,-40,,,,\n" for i in range(10))
    path.write_text(HEADER + "\n" + good + bad + later)
    source = ReplaySource(str(path))
    with caplog.at_level(logging.WARNING, logger="gateway.sources.replay"):
        arrays = source.load()
    assert len(arrays) == 2010 and source.rejected == 2
    assert np.all(np.diff(arrays.t_s) > 0) and arrays.t_s[2000] == 6.0
    assert source.last_rejected == "t=5 s: gyro out of range"
    said = [r.getMessage() for r in caplog.records if "bad.csv" in r.getMessage()]
    assert len(said) == 1 and "rows skipped (one: line 2003: " in said[0]


def test_the_columns_grow_and_take_a_fused_quaternion_first_seen_late():
    from gateway.sources.replay_loading import _Columns
    raw = np.column_stack([np.arange(8.0), np.ones((8, 9))])  # t, a, g, m: k x 10
    fused = np.column_stack([np.arange(8.0, 12.0), np.full((4, 6), np.nan), np.ones((4, 3)),
                             np.tile([1.0, 0.0, 0.0, 0.0], (4, 1))])  # accel/gyro empty, q set
    mixed = np.column_stack([np.arange(12.0, 14.0), np.ones((2, 9)), np.tile([0.0, 1.0, 0.0, 0.0], (2, 1))])
    # a CSV row with raw values and an orientation is ours: the orientation is the filter's, not played
    # (a foreign MCAP's row keeps both: its orientation plays, its raw values go along)
    mixed = replay_loading.ReplayLoad(Path("x.csv"))._usable(mixed.copy())
    columns = _Columns(4)
    before = None
    for block in (raw, fused, mixed):
        columns.append(block)
        before = before or columns.arrays()
    arrays = columns.arrays()
    assert len(arrays) == 14 and list(arrays.t_s) == list(range(14))
    assert len(before) == 8 and list(before.t_s) == list(range(8))  # a snapshot taken before growing stays whole
    assert np.isnan(arrays.quat[:8]).all() and (arrays.quat[8:12] == [1, 0, 0, 0]).all()
    assert np.isnan(arrays.quat[12:]).all()  # a recorded orientation beside raw values is not played
    assert arrays.sample(9).quat == (1.0, 0.0, 0.0, 0.0) and arrays.sample(9).accel_mps2 is None
    assert arrays.sample(12).accel_mps2 == (1.0, 1.0, 1.0) and arrays.sample(12).quat is None


def test_a_closed_replay_stops_loading(long_csv, monkeypatch):
    gate, real = Gate(), replay_loading.read_narrow_blocks
    blocks = []

    def counted(*args, **kwargs):
        for i, block in enumerate(real(*args, **kwargs)):
            blocks.append(len(block))
            yield block
            if i == 0:
                gate.hold()
    monkeypatch.setattr(replay_loading, "read_narrow_blocks", counted)
    source = ReplaySource(str(long_csv))
    source._start_load()
    assert gate.reached.wait(timeout_s(10))
    source.close()
    gate.open()
    assert source._load.wait(timeout_s(10))
    assert len(blocks) <= 2 and "loading stopped" in str(source._load.error)
