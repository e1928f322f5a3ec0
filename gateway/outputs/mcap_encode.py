"""Block encoders for the recording's messages: a whole block of samples (numpy arrays) into the
bytes of each `/imu` and `/mag` message (ROS 2 CDR, little-endian), `/tf` (foxglove.FrameTransform,
protobuf) and `/imuscope` (JSON), exactly as mcap-ros2-support's encoder and the foxglove-sdk write
them one at a time (tests/test_mcap_export_fast.py decodes every one with them).

CDR layout (after the 4-byte encapsulation header 00 01 00 00; alignment counts from its end):
stamp sec int32, nanosec uint32, frame_id uint32 length + "board\\0", padding to 8, then float64s.
"""

from __future__ import annotations

import numpy as np

from ..quaternion_np import to_xyzw

FRAME_ID = b"board\x00"
_CDR_LE = 0x00000100  # bytes 00 01 00 00 read as a little-endian uint32


def _cdr_dtype(doubles: int) -> np.dtype:
    return np.dtype([("enc", "<u4"), ("sec", "<i4"), ("nsec", "<u4"), ("flen", "<u4"), ("frame", "S6"),
                     ("pad", "V6"), ("v", "<f8", (doubles,))])


IMU_CDR = _cdr_dtype(37)  # orientation 4, covariance 9, angular velocity 3 + 9, acceleration 3 + 9
MAG_CDR = _cdr_dtype(12)  # field 3, covariance 9
assert IMU_CDR.itemsize == 324 and MAG_CDR.itemsize == 124


def stamps_ns(t_s: np.ndarray) -> np.ndarray:
    """builtin_interfaces/Time as integer ns (rounded half to even, as Python's round; never < 0)."""
    return np.maximum(np.round(np.asarray(t_s, dtype=float) * 1e9), 0).astype(np.int64)


def _header(out: np.ndarray, ns: np.ndarray) -> None:
    out["enc"] = _CDR_LE
    out["sec"] = ns // 1_000_000_000
    out["nsec"] = ns % 1_000_000_000
    out["flen"] = len(FRAME_ID)
    out["frame"] = FRAME_ID


def split(blob: np.ndarray) -> list[bytes]:
    """A structured array's records as one bytes object each (what a writer's log call takes)."""
    return np.ascontiguousarray(blob).view(f"V{blob.dtype.itemsize}").ravel().tolist()


def imu_cdr(ns: np.ndarray, accel: np.ndarray, gyro: np.ndarray, quat: np.ndarray) -> list[bytes]:
    """k Imu messages (324 bytes each). NaN rows of accel, gyro or quat (w, x, y, z) are "not
    provided": zeros with covariance element 0 = -1 (orientation (0, 0, 0, 1) for no quat)."""
    out = np.zeros(len(ns), dtype=IMU_CDR)
    fill_imu(out, ns, accel, gyro, quat)
    return split(out)


def fill_imu(out: np.ndarray, ns: np.ndarray, accel: np.ndarray, gyro: np.ndarray, quat: np.ndarray) -> None:
    """Imu messages into `out`: an array of IMU_CDR's fields (zeroed; it may hold more, as a record
    around the message does). (Blocks with every value provided, the usual ones, are copied as they
    are: the covariances' zeros are the zeroed bytes.)"""
    _header(out, ns)
    v = out["v"]
    no_q = np.isnan(quat[:, 0])
    if not no_q.any():
        v[:, 0:3] = quat[:, 1:4]
        v[:, 3] = quat[:, 0]
    else:
        v[:, 0:4] = np.where(no_q[:, None], (0.0, 0.0, 0.0, 1.0), to_xyzw(quat))
        v[:, 4] = np.where(no_q, -1.0, 0.0)
    for col, values in ((13, gyro), (25, accel)):
        absent = np.isnan(values[:, 0])
        if not absent.any():
            v[:, col:col + 3] = values
            continue
        v[:, col:col + 3] = np.where(absent[:, None], 0.0, values)
        v[:, col + 3] = np.where(absent, -1.0, 0.0)


def mag_cdr(ns: np.ndarray, field_T: np.ndarray) -> list[bytes]:
    """k MagneticField messages (124 bytes each), covariance unknown (zeros)."""
    out = np.zeros(len(ns), dtype=MAG_CDR)
    fill_mag(out, ns, field_T)
    return split(out)


def fill_mag(out: np.ndarray, ns: np.ndarray, field_T: np.ndarray) -> None:
    """MagneticField messages into `out` (zeroed, of MAG_CDR's fields or more)."""
    _header(out, ns)
    out["v"][:, 0:3] = field_T


_TF_FRAMES = np.frombuffer(b"\x12\x05world\x1a\x05board\x22\x00", dtype=np.uint8)  # parent, child,
# translation (all zeros: an empty message)
_VARINT_BYTES = 5  # int32 seconds and nanoseconds (< 2^35)


def _varints(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Protobuf varints of non-negative integers below 2^35: k x 5 bytes (the unused ones zero) and
    each one's length."""
    v = values.astype(np.int64)
    length = 1 + sum((v >= 1 << (7 * j)).astype(np.int64) for j in range(1, _VARINT_BYTES))
    out = np.empty((len(v), _VARINT_BYTES), dtype=np.uint8)
    for j in range(_VARINT_BYTES):
        out[:, j] = ((v >> (7 * j)) & 0x7F) | ((length > j + 1) << 7)
    return out, length


def frame_transforms(ns: np.ndarray, quat: np.ndarray) -> list[bytes]:
    """foxglove.FrameTransform world -> board per row, as the sdk's encoder writes it (proto3: fields
    equal to zero left out, -0.0 as well). The usual row (seconds and nanoseconds set, no component
    zero) is laid out directly, one layout per pair of varint lengths; any other row through
    `_any_frame_transforms`."""
    k = len(ns)
    if not k:
        return []
    sec, nsec = ns // 1_000_000_000, ns % 1_000_000_000
    q = np.ascontiguousarray(to_xyzw(quat), dtype="<f8")
    sec_bytes, sec_len = _varints(sec)
    nsec_bytes, nsec_len = _varints(nsec)
    usual = (sec != 0) & (nsec != 0) & (q != 0).all(axis=1)
    out = np.empty(k, dtype=object)
    raw = q.view(np.uint8).reshape(k, 4, 8)
    shape = np.where(usual, sec_len * 8 + nsec_len, -1)  # (lengths 1..5 each)
    for key in np.unique(shape).tolist():
        rows = np.flatnonzero(shape == key)
        if key < 0:
            out[rows] = _any_frame_transforms(sec[rows], nsec[rows], q[rows])
            continue
        ls, ln = divmod(key, 8)
        o = 4 + ls + ln  # after the timestamp: 0a len 08 sec.. 10 nsec..
        m = np.empty((len(rows), o + 54), dtype=np.uint8)
        m[:, 0], m[:, 1], m[:, 2] = 0x0A, 2 + ls + ln, 0x08
        m[:, 3:3 + ls] = sec_bytes[rows, :ls]
        m[:, 3 + ls] = 0x10
        m[:, 4 + ls:o] = nsec_bytes[rows, :ln]
        m[:, o:o + 16] = _TF_FRAMES
        m[:, o + 16], m[:, o + 17] = 0x2A, 36  # rotation: four doubles
        rotation = m[:, o + 18:].reshape(len(rows), 4, 9)
        rotation[:, :, 0] = (0x09, 0x11, 0x19, 0x21)  # x, y, z, w
        rotation[:, :, 1:] = raw[rows]
        out[rows] = _cut(m)
    return out.tolist()


def _any_frame_transforms(sec: np.ndarray, nsec: np.ndarray, q: np.ndarray) -> list[bytes]:
    """FrameTransforms of any stamps and quaternions (x, y, z, w), cut from `frame_transform_slots`."""
    m, used, lengths = frame_transform_slots(sec, nsec, q)
    k = len(sec)
    flat = m[used]  # every message's bytes, back to back
    if (lengths == lengths[0]).all():
        return _cut(flat.reshape(k, int(lengths[0])))
    starts = np.cumsum(lengths) - lengths
    out = np.empty(k, dtype=object)
    for length in np.unique(lengths).tolist():  # (two or three lengths: the stamps' varints)
        rows = np.flatnonzero(lengths == length)
        out[rows] = _cut(flat[starts[rows, None] + np.arange(length)])
    return out.tolist()


TF_SLOT = 68  # bytes of the longest FrameTransform


def frame_transform_slots(sec: np.ndarray, nsec: np.ndarray, q: np.ndarray, m: np.ndarray | None = None,
                          used: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """FrameTransforms of any stamps and quaternions (x, y, z, w) as a k x TF_SLOT byte matrix, the
    bytes each row's message uses marked (proto3 leaves out the fields equal to zero: their
    bytes unmarked), and each message's length. `m`, `used`: k x TF_SLOT arrays to write into
    (every byte is set)."""
    k = len(sec)
    m = np.empty((k, TF_SLOT), dtype=np.uint8) if m is None else m
    used = np.empty((k, TF_SLOT), dtype=bool) if used is None else used
    has_sec, has_nsec = sec != 0, nsec != 0
    sec_bytes, sec_len = _varints(sec)
    nsec_bytes, nsec_len = _varints(nsec)
    m[:, 0] = 0x0A  # 1: timestamp
    m[:, 1] = has_sec * (1 + sec_len) + has_nsec * (1 + nsec_len)
    m[:, 2], m[:, 8] = 0x08, 0x10  # its seconds, nanoseconds
    m[:, 3:8], m[:, 9:14] = sec_bytes, nsec_bytes
    m[:, 14:30] = _TF_FRAMES
    m[:, 30] = 0x2A  # 5: rotation
    nonzero = q != 0
    m[:, 31] = 9 * nonzero.sum(axis=1)
    lanes = np.arange(_VARINT_BYTES)[None, :]
    used[:, 0:2] = True
    used[:, 2], used[:, 8] = has_sec, has_nsec
    used[:, 3:8] = has_sec[:, None] & (lanes < sec_len[:, None])
    used[:, 9:14] = has_nsec[:, None] & (lanes < nsec_len[:, None])
    used[:, 14:32] = True
    raw = q.view(np.uint8).reshape(k, 4, 8)
    for j, tag in enumerate((0x09, 0x11, 0x19, 0x21)):  # x, y, z, w
        col = 32 + 9 * j
        m[:, col] = tag
        m[:, col + 1:col + 9] = raw[:, j]
        used[:, col:col + 9] = nonzero[:, j, None]
    lengths = 20 + has_sec * (1 + sec_len) + has_nsec * (1 + nsec_len) + m[:, 31]
    return m, used, lengths



_ROTATION_ORDER = np.array([sorted(range(4), key=lambda j: not pattern >> j & 1) for pattern in range(16)])  # the
# components a pattern of non-zero ones (bit j: component j) keeps, first, in order
_TF_TEMPLATE = np.zeros(TF_SLOT, dtype=np.uint8)  # a FrameTransform slot's constant bytes
_TF_TEMPLATE[[0, 2, 8, 30]] = 0x0A, 0x08, 0x10, 0x2A
_TF_TEMPLATE[14:30] = _TF_FRAMES
_TF_TEMPLATE[[32, 41, 50, 59]] = 0x09, 0x11, 0x19, 0x21
_TF_FIELDS = {"length": ("u1", 1), "sec": ("<u4", 3), "sec_5": ("u1", 7), "nsec": ("<u4", 9), "nsec_5": ("u1", 13),
              "rotation": ("u1", 31), "x": ("<f8", 33), "y": ("<f8", 42), "z": ("<f8", 51), "w": ("<f8", 60)}
_TF_SLOT_FIELDS = np.dtype({"names": list(_TF_FIELDS), "formats": [f for f, _ in _TF_FIELDS.values()],
                            "offsets": [o for _, o in _TF_FIELDS.values()], "itemsize": TF_SLOT})
_VARINT_ENDS = np.array([1 << 7 * j for j in range(1, _VARINT_BYTES)])
_VARINT_MORE = np.array([sum(0x80 << 8 * j for j in range(n - 1)) for n in range(_VARINT_BYTES + 1)], dtype=np.uint64)


def _varint_words(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`_varints` as one little-endian word each (its first 5 bytes) and the lengths."""
    v = values.astype(np.uint64)
    length = np.searchsorted(_VARINT_ENDS, v, side="right") + 1
    word = v & 0x7F
    for j in range(1, _VARINT_BYTES):
        word |= (v << np.uint64(j)) & np.uint64(0x7F << 8 * j)
    word |= np.take(_VARINT_MORE, length)
    return word, length


def frame_transform_packed(sec: np.ndarray, nsec: np.ndarray, q: np.ndarray,
                           m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`frame_transform_slots` into `m` (k x TF_SLOT, its rows' bytes contiguous) without the
    marks, the rotation's components moved up over those left out (so bytes 32.. hold the
    rotation's fields back to back): each message is its bytes 0..2 + s, then 8..8 + n, then
    14..14 + 18 + rotation, with s and n (the lengths of the seconds and nanoseconds fields, 0
    when left out) returned with the messages' lengths. The constant bytes go in as one row, the
    others as fields of the slot (`_TF_FIELDS`)."""
    k = len(sec)
    slot = m.view(_TF_SLOT_FIELDS)[:, 0]
    m[:] = _TF_TEMPLATE
    sec_word, sec_len = _varint_words(sec)
    nsec_word, nsec_len = _varint_words(nsec)
    sec_field = np.where(sec != 0, 1 + sec_len, 0)
    nsec_field = np.where(nsec != 0, 1 + nsec_len, 0)
    slot["length"] = sec_field + nsec_field
    slot["sec"] = sec_word
    slot["sec_5"] = sec_word >> np.uint64(32)
    slot["nsec"] = nsec_word
    slot["nsec_5"] = nsec_word >> np.uint64(32)
    whole = q.all()  # (every component non-zero: the usual rotation)
    nonzero = None if whole else q != 0
    rotation = np.full(k, 36) if whole else 9 * np.count_nonzero(nonzero, axis=1)
    slot["rotation"] = rotation
    for j, name in enumerate("xyzw"):
        slot[name] = q[:, j]
    if not whole:
        fields = m[:, 32:32 + 36]
        fields.shape = (k, 4, 9)  # (a view of m: raises rather than copy)
        rows = np.flatnonzero(~nonzero.all(axis=1))
        pattern = nonzero[rows] @ (1, 2, 4, 8)
        fields[rows] = fields[rows[:, None], _ROTATION_ORDER[pattern]]
    return sec_field, nsec_field, 20 + sec_field + nsec_field + rotation


def _cut(rows: np.ndarray) -> list[bytes]:
    """The rows of a k x n byte matrix as k bytes objects."""
    return np.ascontiguousarray(rows).view(f"V{rows.shape[1]}").ravel().tolist()


def info_samples(seq: np.ndarray, t_s: np.ndarray) -> list[bytes]:
    """/imuscope `{"type":"sample","seq","t","rx":null,"health":null}` per row (t: the exact float,
    Python's shortest repr), formatted in one operation and cut at the newlines."""
    k = len(t_s)
    if not k:
        return []
    cells: list = [0, 0.0] * k
    cells[0::2] = seq.tolist()
    cells[1::2] = np.asarray(t_s, dtype=float).tolist()
    text = (b'{"type":"sample","seq":%d,"t":%r,"rx":null,"health":null}\n' * k) % tuple(cells)
    return text.split(b"\n")[:-1]


def info_sample_slots(seq: np.ndarray, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`info_samples` as a k x n byte matrix (n: the longest; each row zero-padded) and each
    message's length."""
    parts = info_samples(seq, t_s)
    if not parts:
        return np.zeros((0, 1), dtype=np.uint8), np.zeros(0, dtype=np.int64)
    lengths = np.fromiter(map(len, parts), dtype=np.int64, count=len(parts))
    slots = np.array(parts, dtype=f"S{int(lengths.max())}")
    return slots.view(np.uint8).reshape(len(parts), -1), lengths




_INFO_HEAD, _INFO_T, _INFO_TAIL = b'{"type":"sample","seq":', b',"t":', b',"rx":null,"health":null}'
_PLACES = 6  # decimal places of the times laid out in numpy
_MICRO = 10.0 ** _PLACES
_POSITIONAL = (1e-4, 1e9)  # t in here: repr is positional, and no two 6-place decimals round to one float
_TAILS = np.zeros((_PLACES + 1, 32), dtype=np.uint8)  # room for n fraction digits, then the tail
for _n in range(_PLACES + 1):
    _TAILS[_n, _n:_n + len(_INFO_TAIL)] = np.frombuffer(_INFO_TAIL, dtype=np.uint8)
_DIGITS_MASK = np.array([(1 << 8 * n) - 1 for n in range(_PLACES + 1)], dtype="<u8")  # a word's first n bytes
_DIGITS3 = np.frombuffer(b"".join(b"%03d\0" % i for i in range(1000)), dtype="<u4").astype("<u8")
_DIGITS4 = np.frombuffer(b"".join(b"%04d" % i for i in range(10_000)), dtype="<u4")  # ASCII digits each
_SIGNIFICANT3 = np.array([len((b"%03d" % i).rstrip(b"0")) for i in range(1000)], dtype=np.intp)  # up to
# the last digit other than 0 (0 for 000)


def _decimal_digits(n: np.ndarray, width: int) -> np.ndarray:
    """Non-negative integers as `width` ASCII digits each, right-aligned (leading zeros), four
    digits at a time from `_DIGITS4`."""
    groups = -(-width // 4)
    n = n.astype(np.uint32 if not len(n) or int(n.max()) < 2**32 else np.int64)
    out = np.empty((len(n), groups), dtype="<u4")
    for g in range(groups - 1, -1, -1):
        rest = n // 10_000
        np.take(_DIGITS4, n - rest * 10_000, out=out[:, g])
        n = rest
    return out.view(np.uint8).reshape(len(n), 4 * groups)[:, 4 * groups - width:]


def _digit_count(n: np.ndarray) -> np.ndarray:
    """How many decimal digits each non-negative integer has."""
    low, high = (int(n.min()), int(n.max())) if len(n) else (0, 0)
    count = np.full(len(n), len(str(low)), dtype=np.int64)
    for j in range(len(str(low)), len(str(high))):
        count += n >= 10 ** j
    return count


def exact_micro_times(t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which times `info_sample_text` lays out in numpy, and those times in microseconds (floats
    holding integers; 0 for the others).

    A time t qualifies when micro = round(t * 1e6) gives back t exactly: micro / 1e6 == t (micro
    is an integer below 2^53, so the division is exact before its one rounding: t is the float
    nearest the decimal micro/10^6), and 1e-4 <= t < 1e9 (or t is +0.0). Then Python's shortest
    repr of t is that decimal, its trailing zeros dropped (one fraction digit kept: "5.0"): below
    1e9 < 2^30 a float's ulp is at most 2^-23 < 1e-6, so the decimal is the only one of 6 places or
    fewer that rounds to t, and a shorter repr would be one of them (a string of fewer digits ending
    below 1e-6 would have to lie within an ulp of a power of ten at 1e-4 or above, which has one
    digit); from 1e-4 on repr writes t without an exponent. Other times go to Python's repr."""
    t = np.asarray(t_s, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        micro = np.round(t * _MICRO)
        exact = micro / _MICRO == t
        exact &= t < _POSITIONAL[1]
        positional = t >= _POSITIONAL[0]
        if not positional.all():
            positional |= (t == 0) & ~np.signbit(t)
        exact &= positional
    return exact, (micro if exact.all() else np.where(exact, micro, 0.0))


def info_sample_text(seq: np.ndarray, t_s: np.ndarray, lead: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """`info_sample_slots` laid out in numpy: the same k x n matrix (zero-padded, n the longest)
    and lengths; `lead`: that many columns ahead of the text, for the caller to fill (the matrix
    k x (lead + n + 32), contiguous: room at the end).

    The digits of seq and t are made for the rows whose t `exact_micro_times` takes (and seq >=
    0), the others formatted by `info_samples` (Python's repr). A row's text is the head, seq,
    ',"t":', t's integer digits, '.', then its fraction digits and the tail: a row of `_TAILS`
    (the tail after that many digits), the digits over its first bytes. The pieces up to the '.'
    lie at columns set by the counts of digits of seq and of t's integer part: the same for the
    rows of a block but for a few blocks (then laid out one pair of counts at a time)."""
    seq = np.asarray(seq, dtype=np.int64)
    k = len(seq)
    if not k:
        return np.zeros((0, lead + 1), dtype=np.uint8), np.zeros(0, dtype=np.int64)
    fast, micro = exact_micro_times(t_s)
    if (seq < 0).any():
        fast &= seq >= 0
    whole = np.floor(micro / _MICRO)  # (exact: micro / 1e6 is t)
    fraction = (micro - whole * _MICRO).astype(np.uint32)
    whole = whole.astype(np.uint32)
    high = fraction // 1000
    low = fraction - high * 1000
    places = np.take(_SIGNIFICANT3, low)
    places += 3
    np.copyto(places, np.maximum(np.take(_SIGNIFICANT3, high), 1), where=low == 0)
    seq_digits = _digit_count(seq if len(fast) == 0 or fast.all() else np.where(fast, seq, 0))
    whole_digits = _digit_count(whole)
    head, t_key = len(_INFO_HEAD), len(_INFO_T)
    lengths = head + seq_digits + t_key + whole_digits + 1 + places + len(_INFO_TAIL)
    slow = np.flatnonzero(~fast)
    slow_text = None
    if len(slow):
        parts = info_samples(seq[slow], np.asarray(t_s, dtype=float)[slow])
        lengths[slow] = np.fromiter(map(len, parts), dtype=np.int64, count=len(parts))
        slow_text = np.array(parts, dtype=f"S{int(lengths[slow].max())}")
    width = int(lengths.max())
    tail_width = _TAILS.shape[1]
    m = np.zeros((k, lead + width + tail_width), dtype=np.uint8)  # (room for each row's tail at its longest)
    tails = np.take(_TAILS, places, axis=0)
    first = tails.view("<u8")[:, 0]  # (the fraction digits, then the tail's first bytes)
    mask = np.take(_DIGITS_MASK, places)
    digits = np.take(_DIGITS3, high)
    digits |= np.take(_DIGITS3, low) << 24
    digits &= mask
    first &= ~mask
    first |= digits
    if len(slow) < k:
        key = seq_digits * 16 + whole_digits
        pairs = [int(key[0])] if not len(slow) and key.min() == key.max() else np.unique(key[fast]).tolist()
        for pair in pairs:
            rows = slice(None) if len(pairs) == 1 and not len(slow) else np.flatnonzero(fast & (key == pair))
            ds, dw = divmod(pair, 16)
            line = m[rows, lead:]
            line[:, :head + ds + t_key + dw + 1] = np.frombuffer(_INFO_HEAD + b"0" * ds + _INFO_T + b"0" * dw + b".",
                                                                  dtype=np.uint8)
            at = head
            line[:, at:at + ds] = _decimal_digits(seq[rows], ds)
            at += ds + t_key
            line[:, at:at + dw] = _decimal_digits(whole[rows], dw)
            at += dw + 1
            line[:, at:at + tail_width] = tails[rows]
            if not isinstance(rows, slice):
                m[rows, lead:] = line
    if slow_text is not None:
        m[slow, lead:lead + slow_text.itemsize] = slow_text.view(np.uint8).reshape(len(slow), -1)
    return (m, lengths) if lead else (m[:, :width], lengths)
