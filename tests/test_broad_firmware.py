"""A real BROAD recording through the whole simulated chain (benchmarks/broad_chain.py): resampled to
the sensors' ODRs, quantized by the simavr sensor models, sampled and framed by the real firmware ELF,
read from the pty, decoded and filtered by `python -m gateway` (default filter), scored against the
motion-capture truth at each sample's sensor time, beside the same data straight into the filter.

BROAD is found by benchmarks/broad_data.py ($IMUSCOPE_BROAD_DIR or ../shared/data/broad); without it
the test fails with one line saying where to get it.
"""

import numpy as np
import pytest

from benchmarks import broad_chain
from conftest import timeout_s
from gateway.filters import DEFAULT_FILTER

pytestmark = pytest.mark.external  # simavr and the AVR toolchain

# 06: fast rotation (peaks ~440 dps in this window: the gyro goes to +-500 dps by SET_FS), 30 s from 10 s
# before its first movement: 10 s at rest, then 20 s of motion.
TRIAL, SECONDS = "06", 30.0
# The firmware, quantization and link against the direct path, deg, each of total / heading /
# inclination. Measured here: trial 06 -0.01 / +0.01 / -0.10, trial 10 (25 s) +0.01 / +0.02 / -0.00:
# the chain's samples are the truth's at the sensor ticks to within one LSB; what differs is 200 Hz
# instead of 285.7 Hz into the filter and the 400 Hz / 220 Hz resampling.
BOUND_DEG = 0.3


@pytest.fixture(scope="module")
def chain():
    try:
        path = broad_chain.trial_paths([TRIAL])[0]
        return broad_chain.run_trial(path, SECONDS, "fit", DEFAULT_FILTER, timeout_s=timeout_s(600))
    except broad_chain.ChainError as exc:
        message = str(exc)
    pytest.fail(message, pytrace=False)


def test_every_frame_arrives_at_the_firmwares_rate(chain):
    result, run, window = chain
    print(f"{result.samples} samples, {result.rate_hz:.2f} Hz, {result.link_bytes_per_s:.0f} B/s, "
          f"wall {result.wall_s:.1f} s, full scales {result.config}")
    assert result.frames_lost == 0 and result.seq_gaps == 0 and result.crc_errors == 0
    assert result.rate_hz == pytest.approx(200.0, rel=1e-3)
    assert result.samples >= 0.99 * 200 * window.duration_s
    assert result.config.gyro_fs_dps == 500 and result.clipped == 0.0  # checked against the INFO frame too
    # each decoded gyro / accel reading is BROAD's data at that sensor's latest ODR tick (400 Hz) before
    # the sample's sensor time, to within half an LSB (the models round): resampling, axes, scale, time
    # all line up. After the SET_FS frames (at 0.1 s) only: before them the gyro ran at +-245 dps.
    keep = (run.t_s <= window.duration_s) & (run.t_s > 0.5)
    tick = np.floor(run.t_s[keep] * 400.0) / 400.0
    for got, src, lsb in ((run.gyro_radps, window.gyr, np.radians(0.0175)),  # 17.5 mdps/LSB at +-500 dps
                          (run.accel_mps2, window.acc, 0.001 * 9.80665)):    # 1 mg/LSB at +-2 g
        want = np.column_stack([np.interp(tick, window.t, src[:, i]) for i in range(3)])
        assert np.abs(got[keep] - want).max() < 0.51 * lsb


def test_the_gateway_ran_the_default_filter_over_exactly_the_decoded_samples(chain):
    result, run, window = chain
    keep = run.t_s <= window.duration_s
    again = broad_chain.refilter(window, run, DEFAULT_FILTER)
    assert np.abs(again - run.quat[keep]).max() < 1e-12


def test_the_firmware_quantization_and_link_cost_a_few_tenths_of_a_degree_at_most(chain):
    result, _, _ = chain
    print(f"RMSE total/heading/inclination: chain {result.chain}, told the rate {result.refiltered}, "
          f"direct {result.direct}")
    assert all(np.isfinite(result.refiltered)) and all(np.isfinite(result.direct))
    assert result.direct[0] < 5.0  # the direct path itself works (a broken window would make both bad)
    for chain_deg, told, direct in zip(result.chain, result.refiltered, result.direct):
        assert abs(told - direct) < BOUND_DEG
        assert abs(chain_deg - direct) < BOUND_DEG  # the gateway's own output (VQF's sample time from
        # the steady steps: told the firmware's short first step it was ~4 deg off on this window)
