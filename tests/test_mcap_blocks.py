"""An MCAP's IMU topic a block at a time (gateway/outputs/mcap_blocks.py): the very rows and notes
of the whole-file reader, foreign files and ours, in bounded memory; files that need the whole read
(chunks out of order, stamps going back) get it."""

import numpy as np
import pytest

from gateway.cli.export import run_export
from gateway.outputs import mcap_blocks
from gateway.outputs.csv_recording import CsvRecorder
from gateway.outputs.mcap_reader import McapReadError, read_imu
from gateway.sources.simulator import Simulator
from test_mcap_foreign import RATE_HZ, T0_NS, write_foreign


def _whole(path, topic=None):
    imu = read_imu(path, topic)
    return np.column_stack([imu.t_s, imu.accel_mps2, imu.gyro_radps, imu.mag_uT, imu.quat]), imu.notes


def _streamed(path, topic=None):
    notes = []
    blocks = list(mcap_blocks.imu_blocks(path, topic, on_notes=notes.extend))
    return (np.concatenate(blocks) if blocks else np.empty((0, 14))), notes, len(blocks)


BACK = [T0_NS + i * (10**9 // RATE_HZ) - (5 * 10**8 if 700 <= i < 800 else 0) for i in range(2000)]
CASES = {
    "plain": dict(n=3000, chunk_size=4096),
    "two topics": dict(n=3000, topics=("/robot/imu", "/arm/imu"), chunk_size=4096),
    "orientation": dict(n=2000, orientation=True, chunk_size=8192),
    "gyro unknown": dict(n=2000, gyro=False, chunk_size=8192),
    "no magnetometer": dict(n=2000, mag=False, chunk_size=8192),
    "one chunk": dict(n=3000),
    "chunks out of order": dict(n=2000, order=list(range(1000, 2000)) + list(range(1000)), chunk_size=4096),
    "stamps going back": dict(n=2000, stamps=BACK, chunk_size=4096),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_blocks_are_the_whole_readers_rows_and_notes(tmp_path, case):
    path = tmp_path / "f.mcap"
    write_foreign(path, **CASES[case])
    for topic in ([None, "/arm/imu"] if case == "two topics" else [None]):
        rows, notes = _whole(path, topic)
        got, got_notes, blocks = _streamed(path, topic)
        assert np.array_equal(got, rows, equal_nan=True) and got_notes == notes
        streamed = mcap_blocks._survey(path, topic) is not None
        assert streamed == (case not in ("chunks out of order", "stamps going back"))
        assert blocks > 10 or not streamed or case == "one chunk" or not len(rows)


def test_a_file_cut_mid_chunk_gives_its_readable_rows_and_says_so(tmp_path):
    path = tmp_path / "f.mcap"
    write_foreign(path, n=3000, chunk_size=4096)
    data = path.read_bytes()
    path.write_bytes(data[:len(data) * 2 // 3])
    rows, notes = _whole(path)
    got, got_notes, _ = _streamed(path)
    assert len(got) and np.array_equal(got, rows, equal_nan=True) and got_notes == notes
    assert any("recovered" in n for n in got_notes)


def test_our_recording_streams_exactly_in_bounded_memory(tmp_path, monkeypatch):
    csv = tmp_path / "r.csv"
    with CsvRecorder(csv) as rec:
        for s in Simulator("motion", 400.0, seed=3).samples(60.0):
            rec.write(s, None)
    assert run_export([str(csv), "-o", str(tmp_path / "r.mcap")]) == 0
    most = []
    real = mcap_blocks._Stream._drain

    def watched(self, final):
        most.append(max([c.count for c in self.channels.values() if c.kind in ("imu", "mag")], default=0))
        return real(self, final)
    monkeypatch.setattr(mcap_blocks._Stream, "_drain", watched)
    rows, notes = _whole(tmp_path / "r.mcap")
    got, got_notes, blocks = _streamed(tmp_path / "r.mcap")
    assert np.array_equal(got, rows, equal_nan=True) and got_notes == notes == []
    assert len(rows) == 24_000 and blocks > 10 and max(most) < 4_000  # rows held at once: about a chunk's


def test_an_unreadable_file_raises_before_any_block(tmp_path):
    path = tmp_path / "f.mcap"
    path.write_bytes(b"not an mcap at all")
    with pytest.raises(McapReadError, match="not an MCAP file"):
        next(mcap_blocks.imu_blocks(path))
