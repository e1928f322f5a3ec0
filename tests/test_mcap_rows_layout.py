"""The /imuscope JSON laid out in numpy (mcap_encode.info_sample_text, which mcap_rows.row_records
uses) against the generic path it replaced, byte for byte: `info_sample_slots`, Python's repr of
each t, for times at the edges of what the numpy digits take and random ones of every scale."""

from __future__ import annotations

import numpy as np
import pytest

from gateway.outputs import mcap_encode
from gateway.outputs.mcap_encode import info_sample_slots, info_sample_text

# times the numpy digits must leave to Python's repr, or get right at the edges of what they take
HOSTILE_T = [0.0, -0.0, 5e-324, 1e-300, 1e-5, 9.9e-5, 9.99999e-5, 0.0001, np.nextafter(1e-4, 0), np.nextafter(1e-4, 1),
             0.000101, 0.0001234567, 0.001, 0.1, 0.1 + 0.2, 0.5, 1.0, 5.0, 9.999999, 9.9999995, 10.0, 99.999999,
             123.456, 123.4560001, 123.4567891, 1234.0000005, 3600.0025, 65535.999999, 999999.999999, 1e6,
             123456789.123456, 999999999.999999, 999999999.9999995, np.nextafter(1e9, 0), 1e9, 1e9 + 0.5,
             1234567890.123456, 2147483647.999999, 2**31, 1e15, 1e16, 1e17, 1.7976931348623157e308,
             -1e-4, -0.5, -1.5, -1e9, np.inf, -np.inf, np.nan, 2.5e-7, 1.5e-6, 0.0000015, 0.3, 0.7, 1 / 3]


def _check_text(seq, t):
    want, want_len = info_sample_slots(seq, t)
    got, got_len = info_sample_text(seq, t)
    assert got_len.tolist() == want_len.tolist()
    assert got.shape == want.shape
    bad = np.flatnonzero((got != want).any(axis=1))
    assert not len(bad), [(float(t[i]), bytes(want[i]), bytes(got[i])) for i in bad[:5]]


def test_info_text_of_hostile_times_is_pythons_repr():
    t = np.array(HOSTILE_T, dtype=float)
    _check_text(np.arange(len(t)), t)
    _check_text(np.arange(len(t)) + 10**17, t)  # (18 digits)
    for i in range(len(t)):  # each alone: a block with one pair of digit counts
        _check_text(np.array([7]), t[i:i + 1])


def test_info_text_takes_the_exact_times_and_leaves_the_others():
    exact, micro = mcap_encode.exact_micro_times(np.array([0.0, -0.0, 1e-5, 1e-4, 0.1 + 0.2, 0.3, 1e9, 999999999.999999]))
    assert exact.tolist() == [True, False, False, True, False, True, False, True]
    assert micro[exact].tolist() == [0, 100, 300_000, 999_999_999_999_999]


@pytest.mark.parametrize("scale", ["micro", "milli", "float", "grid", "mixed"])
def test_info_text_of_random_times_is_pythons_repr(scale):
    rng = np.random.default_rng(11)
    n = 20_000
    t = {"micro": rng.integers(0, 10**15, n) / 1e6,
         "milli": rng.integers(0, 10**7, n) / 1e3,
         "float": rng.random(n) * 10.0 ** rng.integers(-6, 10, n),
         "grid": 3599.5 + np.arange(n) * 0.0025,  # (sums: not all exact)
         "mixed": np.where(rng.random(n) < 0.5, rng.integers(0, 10**12, n) / 1e6, rng.random(n) * 1e10)}[scale]
    first = int(rng.integers(0, 10**9))
    _check_text(np.arange(first, first + n), t)
    _check_text(rng.integers(0, 2**62, n), t)  # (seq of any length, in any order)
    for lo in range(0, n, 997):  # blocks (few digit counts in each)
        _check_text(np.arange(first + lo, first + lo + 997)[:len(t[lo:lo + 997])], np.sort(t[lo:lo + 997]))


def test_info_text_of_no_rows_and_negative_seq():
    got, lengths = info_sample_text(np.arange(0), np.zeros(0))
    assert got.shape[0] == 0 and len(lengths) == 0
    _check_text(np.array([-1, 5, -12345]), np.array([1.5, 2.5, 3.5]))
