"""Every filter run over a recording a block at a time (`start_batches` with all its times, then
`run_batch` per block, the state carried) gives the very floats one `run_batch` over all of it gives:
what lets `python -m gateway filter` filter block k+1 while block k is written."""

from __future__ import annotations

import numpy as np
import pytest

from gateway.filters import FILTERS, make_filter
from gateway.sources.simulator import Simulator


def _recording(seconds: float = 12.0, rate_hz: float = 400.0):
    samples = list(Simulator("motion", rate_hz, seed=3).samples(seconds))
    t = np.array([s.t_s for s in samples])
    gyro = np.array([s.gyro_radps for s in samples])
    accel = np.array([s.accel_mps2 for s in samples])
    mag = np.array([s.mag_uT if s.mag_uT is not None else (np.nan,) * 3 for s in samples], dtype=float)
    mag[1::4] = np.nan  # a magnetometer slower than the gyro: held between readings
    mag[1500:2300] = np.nan  # and a gap longer than the hold: 6D, then 9D again
    t[3000:] += 0.8  # a pause in the stream
    t[100:110] += 0.0004  # jittered steps: a block's own median would differ from the whole one's
    return t, gyro, accel, mag


# block edges inside mag runs, inside the 6D gap, at the pause, blocks of one row
EDGES = [1, 7, 999, 1000, 1501, 1502, 2299, 2999, 3000, 3001, 4095]


@pytest.mark.parametrize("name", sorted(FILTERS))
def test_blocks_give_the_floats_of_one_batch(name):
    t, gyro, accel, mag = _recording()
    whole = np.asarray(make_filter(name).run_batch(t, gyro, accel, mag))
    f = make_filter(name)
    f.start_batches(t)
    bounds = [0, *EDGES, len(t)]
    blocks = [np.asarray(f.run_batch(t[lo:hi], gyro[lo:hi], accel[lo:hi], mag[lo:hi]))
              for lo, hi in zip(bounds[:-1], bounds[1:])]
    joined = np.concatenate(blocks)
    assert joined.shape == whole.shape == (len(t), 4)
    assert np.isfinite(whole).all()
    assert np.array_equal(joined.view(np.uint64), whole.view(np.uint64))


def test_vqf_blocks_without_the_whole_times_would_differ():
    """(the test above can fail: VQF's sample time from the first block alone is another one)"""
    t, gyro, accel, mag = _recording()
    t = t.copy()
    t[:1000] = t[0] + np.arange(1000) * 0.0026  # the first block's steps are not the recording's
    whole = np.asarray(make_filter("vqf").run_batch(t, gyro, accel, mag))
    f = make_filter("vqf")
    first = np.asarray(f.run_batch(t[:1000], gyro[:1000], accel[:1000], mag[:1000]))
    assert not np.array_equal(first, whole[:1000])
    g = make_filter("vqf")
    g.start_batches(t)
    assert np.array_equal(np.asarray(g.run_batch(t[:1000], gyro[:1000], accel[:1000], mag[:1000])), whole[:1000])
