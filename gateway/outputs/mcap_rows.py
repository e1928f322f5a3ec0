"""Recorded rows (k x 14: t, a, g, m, q, as `csv_recording.read_blocks` gives them) as the MCAP
Message records of a chunk, laid out in numpy: `gateway export` and `gateway filter` write a whole
chunk's records at once instead of one writer call per message.

Each row becomes, in this order, its `/imu` record, its `/mag` record (a row with a magnetometer
reading), its `/tf` record (a row with an orientation) and its `/imuscope` record: the messages
`mcap_encode` encodes, each behind its 31-byte record head (opcode 0x05, record length, channel
id, sequence, log time, publish time: MCAP's Message record). The row is laid out in a byte
matrix with a slot for every record at its longest, the bytes it uses marked; `matrix[used]`
is the chunk's records back to back. Sequences count each channel's messages from 1, and the log
and publish times are the header stamp, as foxglove-sdk's writer wrote them before.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from .mcap_encode import (IMU_CDR, MAG_CDR, TF_SLOT, fill_imu, fill_mag, frame_transform_slots, info_sample_text,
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


_ROW_DTYPES: dict[int, np.dtype] = {}


def _row_dtype(width: int) -> np.dtype:
    """A row of the matrix as fields: the /imu and /mag records, the heads of /tf and /imuscope."""
    if width not in _ROW_DTYPES:
        _ROW_DTYPES[width] = np.dtype({"names": ["imu", "mag", "tf_head", "info_head"],
                                       "formats": [IMU_RECORD, MAG_RECORD, RECORD_HEAD, RECORD_HEAD],
                                       "offsets": [0, _MAG_AT, _TF_AT, _INFO_AT], "itemsize": width})
    return _ROW_DTYPES[width]


_MAG_AT = IMU_RECORD.itemsize
_TF_AT = _MAG_AT + MAG_RECORD.itemsize
_INFO_AT = _TF_AT + HEAD + TF_SLOT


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


def row_records(table: np.ndarray, first_row: int, sequences: dict[int, int]) -> RowRecords:
    """The rows' records. `first_row`: the row number of table[0] (the `seq` of /imuscope);
    `sequences`: each channel's messages so far (updated)."""
    k = len(table)
    t = table[:, 0]
    ns = stamps_ns(t)
    quat = table[:, 10:14]
    has_mag = ~np.isnan(table[:, 7])
    has_tf = ~np.isnan(quat[:, 0])
    n_mag, n_tf = int(has_mag.sum()), int(has_tf.sum())

    def seqs(channel: int, present: np.ndarray | None) -> np.ndarray:
        start = sequences[channel]
        if present is None:
            sequences[channel] = start + k
            return np.arange(start + 1, start + k + 1, dtype=np.int64)
        counted = start + np.cumsum(present, dtype=np.int64)
        sequences[channel] = int(counted[-1]) if k else start
        return counted

    info_text, info_len = info_sample_text(np.arange(first_row, first_row + k), t)
    width = _INFO_AT + HEAD + info_text.shape[1]
    matrix = np.zeros((k, width), dtype=np.uint8)
    used = np.empty((k, width), dtype=bool)
    row = matrix.view(_row_dtype(width)).reshape(k)
    # the row: imu | mag | tf head, tf | info head, info (each slot at its longest)
    imu = row["imu"]
    fill_imu(imu, ns, table[:, 1:4], table[:, 4:7], quat)
    _head(imu, CHANNEL_IMU, seqs(CHANNEL_IMU, None), ns, IMU_CDR.itemsize)
    used[:, :_MAG_AT] = True
    if n_mag:
        mag = row["mag"]
        fill_mag(mag, ns, table[:, 7:10] / UT_PER_T)  # (rows without a reading are left out below)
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
    channels: dict[int, tuple[np.ndarray | None, np.ndarray | int]] = {
        CHANNEL_INFO: (None, after_mag + tf_bytes), CHANNEL_IMU: (None, 0)}
    if n_mag:
        channels[CHANNEL_MAG] = (has_mag if n_mag < k else None, _MAG_AT)
    if n_tf:
        channels[CHANNEL_TF] = (has_tf if n_tf < k else None, after_mag)
    return RowRecords(data, starts, ns, channels)
