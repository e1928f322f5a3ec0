"""The numpy layouts of mcap_rows.row_records against the generic paths they replaced, byte for
byte: `info_sample_text` (the /imuscope JSON's digits made in numpy) against `info_sample_slots`
(Python's repr of each t), `frame_transform_packed` against `frame_transform_slots` (the bytes it
marks), and row_records (each row's runs of bytes copied to their places) against the layout it
replaced (one slot matrix compacted by a mask of the bytes used), kept here as `masked_row_records`
(which shares fill_imu and fill_mag: Imu blocks with every value provided, which fill_imu copies
as they are, are checked against mcap-ros2-support's encoder here too)."""

from __future__ import annotations

import numpy as np
import pytest

from gateway.outputs import mcap_encode
from gateway.outputs.mcap_encode import (IMU_CDR, MAG_CDR, TF_SLOT, fill_imu, fill_mag, frame_transform_slots,
                                         info_sample_slots, info_sample_text, stamps_ns)
from gateway.outputs.mcap_rows import (CHANNEL_IMU, CHANNEL_INFO, CHANNEL_MAG, CHANNEL_TF, HEAD, IMU_RECORD,
                                       MAG_RECORD, RECORD_HEAD, UT_PER_T, RowRecords, _head, block_facts, row_records,
                                       sequence_counter)
from gateway.quaternion_np import to_xyzw

_MAG_AT = IMU_RECORD.itemsize
_TF_AT = _MAG_AT + MAG_RECORD.itemsize
_INFO_AT = _TF_AT + HEAD + TF_SLOT


def _row_dtype(width: int) -> np.dtype:
    return np.dtype({"names": ["imu", "mag", "tf_head", "info_head"],
                     "formats": [IMU_RECORD, MAG_RECORD, RECORD_HEAD, RECORD_HEAD],
                     "offsets": [0, _MAG_AT, _TF_AT, _INFO_AT], "itemsize": width})


def masked_row_records(table: np.ndarray, first_row: int, sequences: dict[int, int]) -> RowRecords:
    """row_records as it was: every record in a slot at its longest, `matrix[used]` the records."""
    k, t, ns, quat, has_mag, has_tf, n_mag, n_tf = block_facts(table)
    seqs = sequence_counter(sequences, k)

    info_text, info_len = info_sample_slots(np.arange(first_row, first_row + k), t)
    width = _INFO_AT + HEAD + info_text.shape[1]
    matrix = np.zeros((k, width), dtype=np.uint8)
    used = np.empty((k, width), dtype=bool)
    row = matrix.view(_row_dtype(width)).reshape(k)
    imu = row["imu"]
    fill_imu(imu, ns, table[:, 1:4], table[:, 4:7], quat)
    _head(imu, CHANNEL_IMU, seqs(CHANNEL_IMU, None), ns, IMU_CDR.itemsize)
    used[:, :_MAG_AT] = True
    if n_mag:
        mag = row["mag"]
        fill_mag(mag, ns, table[:, 7:10] / UT_PER_T)
        _head(mag, CHANNEL_MAG, seqs(CHANNEL_MAG, has_mag), ns, MAG_CDR.itemsize)
    used[:, _MAG_AT:_TF_AT] = has_mag[:, None]
    tf_len = 0
    if n_tf:
        q = np.ascontiguousarray(np.where(has_tf[:, None], to_xyzw(quat), 1.0), dtype="<f8")
        tf_used = used[:, _TF_AT + HEAD:_INFO_AT]
        _, _, tf_len = frame_transform_slots(ns // 1_000_000_000, ns % 1_000_000_000, q,
                                             matrix[:, _TF_AT + HEAD:_INFO_AT], tf_used)
        _head(row["tf_head"], CHANNEL_TF, seqs(CHANNEL_TF, has_tf), ns, tf_len)
        if n_tf < k:
            tf_used &= has_tf[:, None]
    else:
        used[:, _TF_AT + HEAD:_INFO_AT] = False
    used[:, _TF_AT:_TF_AT + HEAD] = has_tf[:, None]
    _head(row["info_head"], CHANNEL_INFO, seqs(CHANNEL_INFO, None), ns, info_len)
    used[:, _INFO_AT:_INFO_AT + HEAD] = True
    matrix[:, _INFO_AT + HEAD:] = info_text
    np.less(np.arange(info_text.shape[1])[None, :], info_len[:, None], out=used[:, _INFO_AT + HEAD:])
    data = matrix[used]

    tf_bytes = np.where(has_tf, HEAD + tf_len, 0)
    after_mag = _MAG_AT + has_mag * MAG_RECORD.itemsize
    row_bytes = after_mag + tf_bytes + HEAD + info_len
    starts = np.zeros(k + 1, dtype=np.int64)
    np.cumsum(row_bytes, out=starts[1:])
    channels: dict = {CHANNEL_INFO: (None, after_mag + tf_bytes), CHANNEL_IMU: (None, 0)}
    if n_mag:
        channels[CHANNEL_MAG] = (has_mag if n_mag < k else None, _MAG_AT)
    if n_tf:
        channels[CHANNEL_TF] = (has_tf if n_tf < k else None, after_mag)
    return RowRecords(data, starts, ns, channels)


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
    t = np.array([0.0, -0.0, 1e-5, 1e-4, 0.1 + 0.2, 0.3, 1e9, 999999999.999999])
    exact, micro = mcap_encode.exact_micro_times(t)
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


def test_frame_transform_packed_is_the_marked_bytes():
    rng = np.random.default_rng(3)
    k = 4000
    ns = np.concatenate([[0, 1, 999_999_999, 10**9, 127 * 10**9 + 127],
                         rng.integers(0, 2**31 * 10**9, k - 5)])
    q = rng.normal(size=(k, 4))
    zero = rng.random((k, 4)) < 0.2
    q[zero] = np.where(rng.random(zero.sum()) < 0.5, 0.0, -0.0)
    q = np.ascontiguousarray(q, dtype="<f8")
    sec, nsec = ns // 10**9, ns % 10**9
    m, used, lengths = frame_transform_slots(sec, nsec, q)
    packed = np.full((k, TF_SLOT), 0xEE, dtype=np.uint8)
    sec_field, nsec_field, got_len = mcap_encode.frame_transform_packed(sec, nsec, q, packed)
    assert got_len.tolist() == lengths.tolist()
    for i in range(k):
        s, n = int(sec_field[i]), int(nsec_field[i])
        got = bytes(packed[i, :2 + s]) + bytes(packed[i, 8:8 + n]) + bytes(packed[i, 14:14 + lengths[i] - 2 - s - n])
        assert got == bytes(m[i][used[i]]), i


def _table(k: int, rng, t=None, mag=0.7, tf=0.8) -> np.ndarray:
    table = np.full((k, 14), np.nan)
    table[:, 0] = np.sort(rng.random(k) * 4000) if t is None else t
    table[:, 1:7] = rng.normal(size=(k, 6))
    table[:, 4] = np.where(rng.random(k) < 0.05, np.nan, table[:, 4])
    has_mag = rng.random(k) < mag
    table[has_mag, 7:10] = rng.normal(size=(int(has_mag.sum()), 3)) * 40
    has_tf = rng.random(k) < tf
    q = rng.normal(size=(k, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    q[rng.random((k, 4)) < 0.1] = 0.0
    table[has_tf, 10:14] = q[has_tf]
    return table


def _same_records(table, first_row, start):
    s1, s2 = dict(start), dict(start)
    want = masked_row_records(table, first_row, s1)
    got = row_records(table, first_row, s2)
    assert s1 == s2
    assert got.starts.tolist() == want.starts.tolist()
    assert got.data.tobytes() == want.data.tobytes()
    assert got.ns.tolist() == want.ns.tolist()
    assert got.channels.keys() == want.channels.keys()
    for cid, (present, within) in want.channels.items():
        g_present, g_within = got.channels[cid]
        assert (present is None) == (g_present is None) and (present is None or (present == g_present).all())
        assert np.array_equal(np.broadcast_to(within, len(table)), np.broadcast_to(g_within, len(table)))
    for lo, hi, base in ((0, len(table), 0), (1, len(table) // 2, 77)):
        d1, i1 = want.cut(lo, hi, base)
        d2, i2 = got.cut(lo, hi, base)
        assert d1.tobytes() == d2.tobytes()
        assert {c: (a.tolist(), b.tolist()) for c, (a, b) in i1.items()} == \
            {c: (a.tolist(), b.tolist()) for c, (a, b) in i2.items()}


@pytest.mark.parametrize("mag,tf", [(1.0, 1.0), (0.0, 0.0), (0.7, 0.8), (0.25, 1.0), (1.0, 0.0), (0.0, 0.3)])
def test_row_records_are_the_masked_layouts(mag, tf):
    rng = np.random.default_rng(int(mag * 10 + tf * 100))
    start = {c: int(rng.integers(0, 2**33)) for c in range(1, 6)}
    for k in (1, 2, 7, 1490):
        _same_records(_table(k, rng, mag=mag, tf=tf), int(rng.integers(0, 10**7)), start)


def test_row_records_of_hostile_times_and_rows():
    rng = np.random.default_rng(8)
    t = np.array([x for x in HOSTILE_T if not np.isnan(x) and x < 2**31 and x > -1e300] * 3)
    table = _table(len(t), rng, t=t)
    table[::5, 10:14] = (1.0, 0.0, 0.0, 0.0)  # (a FrameTransform with one component)
    table[1::7, 10:14] = (0.0, -0.0, 0.0, -0.0)  # (none)
    table[2::9, 7:10] = 0.0
    _same_records(table, 0, {c: 0 for c in range(1, 6)})
    _same_records(table, 10**12 - 3, {c: 2**32 - 2 for c in range(1, 6)})  # (seq past 12 digits; sequences wrap)


def test_row_records_of_a_grid_of_times():
    rng = np.random.default_rng(9)
    k = 60_000  # 400 Hz from t = 0, seq and t's integer part across digit counts
    table = _table(k, rng, t=np.arange(k) / 400.0, mag=0.25, tf=1.0)
    start = {c: 0 for c in range(1, 6)}
    for lo in range(0, k, 1490):
        _same_records(table[lo:lo + 1490], lo + 9_990_000, start)
        for cid in start:
            start[cid] += 1490


@pytest.mark.parametrize("absent", [None, "accel", "gyro", "q"])
def test_imu_blocks_with_every_value_or_some_absent_are_mcap_ros2_supports_bytes(absent):
    from gateway.outputs.mcap_recording import IMU_MSGDEF, IMU_TYPE, imu_message, ros2_encoder

    rng = np.random.default_rng(4)
    n = 40
    t = np.sort(rng.random(n) * 1000)
    accel, gyro, q = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), rng.normal(size=(n, 4))
    accel[1], gyro[2], q[3] = (-0.0, 0.0, 1.0), (0.0, -0.0, 0.0), (1.0, 0.0, -0.0, 0.0)
    if absent:
        {"accel": accel, "gyro": gyro, "q": q}[absent][5] = np.nan
    encode = ros2_encoder(IMU_TYPE, IMU_MSGDEF)

    def vec(v):
        return None if np.isnan(v[0]) else tuple(v)
    got = mcap_encode.imu_cdr(stamps_ns(t), accel, gyro, q)
    assert got == [encode(imu_message(float(t[i]), vec(accel[i]), vec(gyro[i]), vec(q[i]))) for i in range(n)]
