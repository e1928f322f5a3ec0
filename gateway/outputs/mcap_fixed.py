"""A chunk's messages of a fixed layout decoded all at once with numpy (the MCAP reader's fast path).

Our own channels are fixed-size records: `/imu` (sensor_msgs/msg/Imu, 324 bytes of CDR) and `/mag`
(MagneticField, 124 bytes), and so is any standard Imu or MagneticField whose frame_id keeps its
length. A message of the chunk is picked out at its offset through a view of the chunk with a
stride of one byte (`records_at`: one gather, no loop over messages), its fields through a
structured dtype. `/imuscope` sample messages (JSON, `{"type":"sample","seq":N,"t":T,...}`) give
their exact sensor time `T` the same way: a window of each message's bytes, the text of `T` picked
out by position and parsed by numpy (`info_times`).

Nothing here trusts the bytes: a message too short for its layout, not little-endian CDR, or whose
frame_id length runs past its end is marked not decoded (the reader then hands it to
mcap-ros2-support's generic decoder, which raises its one line); a JSON message not of the form is
left out (as the regular expression it replaces did).
"""

from __future__ import annotations

import numpy as np

MAX_FRAME_ID = 4096  # a longer frame_id is no standard message's: the generic decoder decides
MESSAGE_HEAD = np.dtype({"names": ["op", "length", "channel", "log_time"], "formats": ["u1", "<u8", "<u2", "<u8"],
                         "offsets": [0, 1, 9, 15], "itemsize": 31})  # a Message record up to its data
_CDR_HEAD = np.dtype({"names": ["enc0", "enc1", "sec", "nsec", "frame_len"],
                      "formats": ["u1", "u1", "<i4", "<u4", "<u4"], "offsets": [0, 1, 4, 8, 12], "itemsize": 16})
INFO_PREFIX = b'{"type":"sample","seq":'
_INFO_T = b',"t":'
_T_CHARS = np.zeros(256, dtype=bool)
_T_CHARS[np.frombuffer(b"-+0123456789.eE", dtype=np.uint8)] = True


def records_at(buf: bytes, starts: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """The records of `dtype` starting at byte offsets `starts` of `buf`, as one structured array
    (a copy). Every start must leave room for a whole record: start + itemsize <= len(buf)."""
    n = len(buf) - dtype.itemsize + 1
    if n <= 0 or not len(starts):
        return np.empty(0, dtype=dtype)
    raw = np.dtype((np.void, dtype.itemsize))  # (plain bytes gather: a copy of each record at once)
    view = np.ndarray(shape=(n,), dtype=raw, buffer=buf, offset=0, strides=(1,))
    out = view[starts].view(dtype)
    return out if dtype.subdtype is None else out.reshape(len(starts), *dtype.shape)


def cdr_layout(buf, s: np.ndarray, e: np.ndarray, width: int, used, values: np.ndarray | None,
               stamp: np.ndarray) -> np.ndarray:
    """The messages at data offsets [s, e) of `buf` as the standard CDR layout (little-endian header
    stamp, frame_id, then `width` float64s): their stamps (s) into `stamp` and, unless `values` is
    None, the doubles numbered `used` (ascending) into `values` (k x len(used)). Returns where a
    message is of that layout (the rows elsewhere are left untouched)."""
    size = len(buf)
    ok = (e - s >= _CDR_HEAD.itemsize) & (e <= size) & (s >= 0)
    head = records_at(buf, s[ok], _CDR_HEAD)
    idx = np.flatnonzero(ok)
    frame_len = head["frame_len"].astype(np.int64)
    base = 4 + ((12 + frame_len + 7) & ~7)  # the doubles, 8-aligned from the end of the 4-byte header
    good = ((head["enc0"] == 0) & (head["enc1"] == 1) & (frame_len <= MAX_FRAME_ID)
            & (base + width * 8 <= (e - s)[idx]))
    idx, head, base = idx[good], head[good], base[good]
    ok[:] = False
    ok[idx] = True
    stamp[idx] = (head["sec"].astype(np.int64) * 1_000_000_000 + head["nsec"].astype(np.int64)) / 1e9
    if values is None or not len(idx):
        return ok
    runs = _runs(list(used))
    for at in np.unique(base).tolist():  # one frame_id length: one structured dtype per run of doubles
        rows = idx if base[0] == at and (base == at).all() else idx[base == at]
        col = 0
        for first, n in runs:  # (only the bytes of the doubles wanted are copied)
            dtype = np.dtype({"names": ["v"], "formats": [("<f8", (n,))], "offsets": [0], "itemsize": n * 8})
            values[rows, col:col + n] = records_at(buf, s[rows] + (at + first * 8), dtype)["v"].reshape(-1, n)
            col += n
    return ok


def _runs(used: list[int]) -> list[tuple[int, int]]:
    """Ascending indices as (first, count) runs of consecutive ones."""
    runs: list[list[int]] = []
    for j in used:
        if runs and runs[-1][0] + runs[-1][1] == j:
            runs[-1][1] += 1
        else:
            runs.append([j, 1])
    return [(a, n) for a, n in runs]


def info_times(buf: bytes, s: np.ndarray, e: np.ndarray, parse: bool = True) -> np.ndarray:
    """The sensor times `t` of the `/imuscope` sample messages at data offsets [s, e) of `buf`, in
    file order (numpy's correctly rounded parse of the decimal text); a message not of the form
    `{"type":"sample","seq":INTEGER,"t":NUMBER,` or `...}` (config messages) has none. `parse`
    False: only how many there are (an array of that length, its values unset)."""
    ok = (s >= 0) & (e <= len(buf)) & (e - s > len(INFO_PREFIX))
    s, e = s[ok], e[ok]
    if not len(s):
        return np.empty(0)
    found = [_info_block(buf, s[lo:lo + INFO_BLOCK], e[lo:lo + INFO_BLOCK], parse)
             for lo in range(0, len(s), INFO_BLOCK)]
    return np.concatenate(found) if len(found) > 1 else found[0]


INFO_BLOCK = 65536  # messages looked at a time (bounds the windows' memory whatever the chunk holds)
_SEQ_WINDOW = len(INFO_PREFIX) + 22  # the prefix, a sign and up to 20 digits, the comma
_T_WINDOW = len(_INFO_T) + 33  # ,"t": then up to 32 characters of the number and what ends it
_PREFIX = np.frombuffer(INFO_PREFIX, dtype=np.uint8)
_T_SEP = np.frombuffer(_INFO_T, dtype=np.uint8)


def _window(buf, at: np.ndarray, size: int) -> np.ndarray:
    """k x size bytes of `buf` from `at` (0 <= at < len(buf)); zeros past the end of `buf`. (They may
    run past a message's end: what is found there is refused by its position.)"""
    dtype = np.dtype((np.uint8, (size,)))
    inside = at + size <= len(buf)
    if inside.all():
        return records_at(buf, at, dtype)
    w = np.zeros((len(at), size), dtype=np.uint8)  # the windows running past the end: from a copy of
    w[inside] = records_at(buf, at[inside], dtype)  # the end, padded with zeros
    tail = max(0, len(buf) - 2 * size)
    padded = bytes(buf[tail:]) + bytes(size)
    w[~inside] = records_at(padded, at[~inside] - tail, dtype)
    return w


_PREFIX_WORDS = np.frombuffer(INFO_PREFIX + b"\0", dtype="<u8")  # 24 bytes: 3 words (the last byte masked)
_LAST_WORD_MASK = np.uint64((1 << 56) - 1)


def _info_block(buf, s: np.ndarray, e: np.ndarray, parse: bool) -> np.ndarray:
    p = len(INFO_PREFIX)
    head = _window(buf, s, _SEQ_WINDOW)
    words = head[:, :24].copy().view("<u8")  # the prefix compared 8 bytes at a time
    keep = ((words[:, 0] == _PREFIX_WORDS[0]) & (words[:, 1] == _PREFIX_WORDS[1])
            & ((words[:, 2] & _LAST_WORD_MASK) == _PREFIX_WORDS[2]))
    head, s, e = head[keep], s[keep], e[keep]
    digits = head[:, p:]
    d0 = (digits[:, 0] == ord("-")).astype(np.int64)  # the seq's digits start here
    after = (digits < ord("0")) | (digits > ord("9"))
    after[:, 0] &= d0 == 0  # (a sign is no digit, and no end of them either)
    d1 = after.argmax(axis=1)  # the first non-digit after them
    good = (d1 > d0) & after.any(axis=1)
    at = p + d1  # ,"t": should be here
    w = _window(buf, np.minimum(s + at, len(buf) - 1), _T_WINDOW)
    good &= (w[:, :len(_INFO_T)] == _T_SEP).all(axis=1)
    w = w[:, len(_INFO_T):]
    stop = ~_T_CHARS.take(w)
    r = stop.argmax(axis=1)  # the number ends here
    end_char = w[np.arange(len(w)), r]
    good &= (stop.any(axis=1) & (r >= 1) & (r <= 32) & ((end_char == ord(",")) | (end_char == ord("}")))
             & (s + at + len(_INFO_T) + r < e))  # all of it inside the message
    if not parse:
        return np.empty(int(good.sum()))
    w, r = w[good, :32], r[good]
    if not len(w):
        return np.empty(0)
    np.multiply(w, np.arange(32) < r[:, None], out=w)  # (the bytes after the number: zeros)
    texts = np.ascontiguousarray(w).view("S32").ravel()
    try:
        return texts.astype(np.float64)
    except ValueError:  # a text of those characters that is no number ("1e", "--"): that one is NaN
        return np.array([_number(x) for x in texts.tolist()])


def _number(text: bytes) -> float:
    try:
        return float(np.array([text], dtype="S32").astype(np.float64)[0])
    except ValueError:
        return float("nan")
