"""Recorded rows (k x 14: t, a, g, m, q, as `csv_recording.read_blocks` gives them) as the MCAP
Message records of a chunk, laid out in numpy: `gateway export` and `gateway filter` write a whole
chunk's records at once instead of one writer call per message.

Each row becomes, in this order, its `/imu` record, its `/mag` record (a row with a magnetometer
reading), its `/tf` record (a row with an orientation) and its `/imuscope` record: the messages
`mcap_encode` encodes, each behind its 31-byte record head (opcode 0x05, record length, channel
id, sequence, log time, publish time: MCAP's Message record). The row is laid out in a byte
matrix with a slot for every record at its longest (the /imuscope one in a matrix of its own),
and each run of bytes of it copied to its place in the chunk's records back to back (see
`row_records`). Sequences count each channel's messages from 1, and the log and publish times
are the header stamp, as foxglove-sdk's writer wrote them before.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from .mcap_encode import (IMU_CDR, MAG_CDR, TF_SLOT, fill_imu, fill_mag, frame_transform_packed, info_sample_text,
                          stamps_ns)
from ..quaternion_np import to_xyzw

CHANNEL_INFO, CHANNEL_IMU, CHANNEL_MAG, CHANNEL_TF = 1, 2, 3, 4  # (the order the sdk gave them)
UT_PER_T = 1e6
MESSAGE_OPCODE = 0x05
RECORD_HEAD = np.dtype({"names": ["op", "length", "channel", "sequence", "log_time", "publish_time"],
                        "formats": ["u1", "<u8", "<u2", "<u4", "<u8", "<u8"],
                        "offsets": [0, 1, 9, 11, 15, 23], "itemsize": 31})
_AFTER_LENGTH = 22  # a Message record's length: these bytes of its head, then the message


def _with_head(message: np.dtype) -> np.dtype:
    """A Message record of a fixed-size message: the record head, then the message's fields."""
    names = list(RECORD_HEAD.names) + list(message.names)
    fields = [RECORD_HEAD.fields[n] for n in RECORD_HEAD.names] + [
        (message.fields[n][0], RECORD_HEAD.itemsize + message.fields[n][1]) for n in message.names]
    return np.dtype({"names": names, "formats": [f[0] for f in fields], "offsets": [f[1] for f in fields],
                     "itemsize": RECORD_HEAD.itemsize + message.itemsize})


IMU_RECORD, MAG_RECORD = _with_head(IMU_CDR), _with_head(MAG_CDR)
HEAD = RECORD_HEAD.itemsize


def _head(out: np.ndarray, channel: int, sequence: np.ndarray, ns: np.ndarray, message_bytes) -> None:
    out["op"] = MESSAGE_OPCODE
    out["length"] = _AFTER_LENGTH + np.asarray(message_bytes)
    out["channel"] = channel
    out["sequence"] = sequence & 0xFFFFFFFF
    out["log_time"] = ns
    out["publish_time"] = ns


def message_record(channel: int, sequence: int, log_time_ns: int, data: bytes) -> bytes:
    """One Message record (a config or marker message) as the rows' records are laid out."""
    return struct.pack("<BQHIQQ", MESSAGE_OPCODE, _AFTER_LENGTH + len(data), channel, sequence & 0xFFFFFFFF,
                       log_time_ns, log_time_ns) + data


_MAG_AT = IMU_RECORD.itemsize
_TF_AT = _MAG_AT + MAG_RECORD.itemsize
_SLOTS_WIDTH = _TF_AT + HEAD + TF_SLOT
_SLOTS = np.dtype({"names": ["imu", "mag", "tf_head"], "formats": [IMU_RECORD, MAG_RECORD, RECORD_HEAD],
                   "offsets": [0, _MAG_AT, _TF_AT], "itemsize": _SLOTS_WIDTH})  # a row's slots but /imuscope's
_LEADING_HEADS: dict[int, np.dtype] = {}


def _leading_head(width: int) -> np.dtype:
    """A row of `width` bytes as the record head at its start."""
    if width not in _LEADING_HEADS:
        _LEADING_HEADS[width] = np.dtype({"names": list(RECORD_HEAD.names),
                                          "formats": [RECORD_HEAD.fields[n][0] for n in RECORD_HEAD.names],
                                          "offsets": [RECORD_HEAD.fields[n][1] for n in RECORD_HEAD.names],
                                          "itemsize": width})
    return _LEADING_HEADS[width]


@dataclass
class RowRecords:
    """A block of rows as Message records: `data` (uint8, the records back to back), `starts` (k + 1:
    where each row's records start in `data`, and its end), and per channel the rows that have a
    message (None: all) with the message's offset from its row's start."""

    data: np.ndarray
    starts: np.ndarray
    ns: np.ndarray
    channels: dict[int, tuple[np.ndarray | None, np.ndarray | int]]

    def cut(self, lo: int, hi: int, base: int) -> tuple[np.ndarray, dict[int, tuple[np.ndarray, np.ndarray]]]:
        """Rows lo..hi as a chunk's records, and per channel the (log times, offsets) of their
        messages, the offsets counted from `base` bytes before the first row (a chunk's prefix)."""
        start = self.starts[lo:hi]
        shift = base - int(self.starts[lo])
        index = {}
        for cid, (present, within) in self.channels.items():
            at = start + shift + (within if isinstance(within, int) else within[lo:hi])
            times = self.ns[lo:hi]
            if present is not None:
                rows = present[lo:hi]
                at, times = at[rows], times[rows]
            if len(times):
                index[cid] = (times, at)
        return self.data[int(self.starts[lo]):int(self.starts[hi])], index


def _put(out: np.ndarray, at: np.ndarray, block: np.ndarray) -> None:
    """Each row of `block` (k x n bytes) into `out` at its offset in `at` (offsets n bytes apart at
    least: a window of n bytes at each offset of `out`, rows of it picked by index, none twice)."""
    n = block.shape[1]
    np.ndarray((len(out) - n + 1, n), dtype=np.uint8, buffer=out, strides=(1, 1))[at] = block


def block_facts(table: np.ndarray) -> tuple:
    """What every layout of a block of rows starts from: k, t, the stamps (ns), the quaternions, which
    rows have a magnetometer reading and an orientation, and how many."""
    t = table[:, 0]
    quat = table[:, 10:14]
    has_mag = ~np.isnan(table[:, 7])
    has_tf = ~np.isnan(quat[:, 0])
    return len(table), t, stamps_ns(t), quat, has_mag, has_tf, int(has_mag.sum()), int(has_tf.sum())


def sequence_counter(sequences: dict[int, int], k: int):
    """seqs(channel, present): the sequences of a channel's messages in k rows (present: the rows
    that have one; None: all), counted on from `sequences` (updated)."""
    def seqs(channel: int, present: np.ndarray | None) -> np.ndarray:
        start = sequences[channel]
        if present is None:
            sequences[channel] = start + k
            return np.arange(start + 1, start + k + 1, dtype=np.int64)
        counted = start + np.cumsum(present, dtype=np.int64)
        sequences[channel] = int(counted[-1]) if k else start
        return counted
    return seqs


def row_records(table: np.ndarray, first_row: int, sequences: dict[int, int]) -> RowRecords:
    """The rows' records. `first_row`: the row number of table[0] (the `seq` of /imuscope);
    `sequences`: each channel's messages so far (updated).

    The records are laid out in a row of slots (`_SLOTS`: the /imu and /mag records, the
    /tf head and FrameTransform, whose bytes `frame_transform_packed` leaves in three runs), the
    /imuscope head and JSON in a matrix of their own; each run of bytes of a row then goes to
    its place in the records back to back (`_put`). A run is copied whole, bytes past its end (the
    varints' unused ones, a row's slot past its message) and all: the runs go in an order that
    writes over those bytes later (the FrameTransform's runs, the /imuscope ones, which run on
    into the next row's /imu record, then the /imu and /mag records)."""
    k, t, ns, quat, has_mag, has_tf, n_mag, n_tf = block_facts(table)
    seqs = sequence_counter(sequences, k)

    matrix = np.zeros((k, _SLOTS_WIDTH), dtype=np.uint8)
    row = matrix.view(_SLOTS).reshape(k)
    imu = row["imu"]
    fill_imu(imu, ns, table[:, 1:4], table[:, 4:7], quat)
    _head(imu, CHANNEL_IMU, seqs(CHANNEL_IMU, None), ns, IMU_CDR.itemsize)
    if n_mag:
        mag = row["mag"]
        fill_mag(mag, ns, table[:, 7:10] / UT_PER_T)  # (rows without a reading are left out below)
        _head(mag, CHANNEL_MAG, seqs(CHANNEL_MAG, has_mag), ns, MAG_CDR.itemsize)
    tf_len = 0
    if n_tf:
        q = np.ascontiguousarray(np.where(has_tf[:, None], to_xyzw(quat), 1.0), dtype="<f8")
        sec_field, nsec_field, tf_len = frame_transform_packed(ns // 1_000_000_000, ns % 1_000_000_000, q,
                                                               matrix[:, _TF_AT + HEAD:])
        _head(row["tf_head"], CHANNEL_TF, seqs(CHANNEL_TF, has_tf), ns, tf_len)
    info, info_len = info_sample_text(np.arange(first_row, first_row + k), t, lead=HEAD)
    _head(info.view(_leading_head(info.shape[1])).reshape(k), CHANNEL_INFO, seqs(CHANNEL_INFO, None), ns, info_len)

    tf_bytes = np.where(has_tf, HEAD + tf_len, 0)
    after_mag = _MAG_AT + has_mag * MAG_RECORD.itemsize
    row_bytes = after_mag + tf_bytes + HEAD + info_len
    starts = np.zeros(k + 1, dtype=np.int64)
    np.cumsum(row_bytes, out=starts[1:])
    info_run = HEAD + (int(info_len.max()) if k else 0)
    assert info_run - HEAD - (int(info_len.min()) if k else 0) <= _MAG_AT  # (its bytes past a row's end: /imu's)
    out = np.empty(int(starts[-1]) + max(info_run, _TF_AT), dtype=np.uint8)
    at = starts[:-1]
    info_at = at + after_mag + tf_bytes
    if n_tf == k and n_mag == k and (tf_len - sec_field - nsec_field == 56).all():
        # (the usual rows: all four records, each rotation with its four fields; the /tf head and
        # first run of its FrameTransform go with the /imu and /mag records, after the /imuscope
        # ones, as its last run leaves no bytes to write over)
        _put(out, info_at, info[:, :info_run])
        _put(out, at, matrix[:, :_TF_AT + HEAD + 8])
        tf = at + _TF_AT + HEAD + 2 + sec_field
        _put(out, tf, matrix[:, _TF_AT + HEAD + 8:_TF_AT + HEAD + 14])
        _put(out, tf + nsec_field, matrix[:, _TF_AT + HEAD + 14:])
    else:
        if n_tf:
            rows = slice(None) if n_tf == k else np.flatnonzero(has_tf)
            tf = (at + after_mag)[rows]
            tf_matrix = matrix[rows, _TF_AT:]
            _put(out, tf, tf_matrix[:, :HEAD + 8])  # head, 0a length, 08 seconds
            tf += HEAD + 2 + sec_field[rows]
            _put(out, tf, tf_matrix[:, HEAD + 8:HEAD + 14])  # 10 nanoseconds
            tf += nsec_field[rows]
            _put(out, tf, tf_matrix[:, HEAD + 14:])  # the frames, the rotation
        _put(out, info_at, info[:, :info_run])
        if n_mag == k:
            _put(out, at, matrix[:, :_TF_AT])
        else:
            _put(out, at, matrix[:, :_MAG_AT])
            if n_mag:
                _put(out, at[has_mag] + _MAG_AT, matrix[has_mag, _MAG_AT:_TF_AT])
    data = out[:int(starts[-1])]

    channels: dict[int, tuple[np.ndarray | None, np.ndarray | int]] = {
        CHANNEL_INFO: (None, after_mag + tf_bytes), CHANNEL_IMU: (None, 0)}
    if n_mag:
        channels[CHANNEL_MAG] = (has_mag if n_mag < k else None, _MAG_AT)
    if n_tf:
        channels[CHANNEL_TF] = (has_tf if n_tf < k else None, after_mag)
    return RowRecords(data, starts, ns, channels)
