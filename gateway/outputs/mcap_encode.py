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


def imu_cdr(ns: np.ndarray, accel: np.ndarray, gyro: np.ndarray, quat: np.ndarray) -> bytes:
    """k Imu messages back to back (324 bytes each). NaN rows of accel, gyro or quat (w, x, y, z) are
    "not provided": zeros with covariance element 0 = -1 (orientation (0, 0, 0, 1) for no quat)."""
    k = len(ns)
    out = np.zeros(k, dtype=IMU_CDR)
    _header(out, ns)
    v = out["v"]
    no_q = np.isnan(quat[:, 0])
    v[:, 0:4] = np.where(no_q[:, None], (0.0, 0.0, 0.0, 1.0), to_xyzw(quat))
    v[:, 4] = np.where(no_q, -1.0, 0.0)
    for col, values in ((13, gyro), (25, accel)):
        absent = np.isnan(values[:, 0])
        v[:, col:col + 3] = np.where(absent[:, None], 0.0, values)
        v[:, col + 3] = np.where(absent, -1.0, 0.0)
    return out.tobytes()


def mag_cdr(ns: np.ndarray, field_T: np.ndarray) -> bytes:
    """k MagneticField messages back to back (124 bytes each), covariance unknown (zeros)."""
    out = np.zeros(len(ns), dtype=MAG_CDR)
    _header(out, ns)
    out["v"][:, 0:3] = field_T
    return out.tobytes()


_TF_FRAMES = b"\x12\x05world\x1a\x05board\x22\x00"  # parent, child, translation (zeros: empty)


def _varint(value: int) -> bytes:
    out = bytearray()
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def frame_transforms(ns: np.ndarray, quat: np.ndarray) -> list[bytes]:
    """foxglove.FrameTransform world -> board per row, as the sdk's encoder writes it (proto3: zero
    fields left out)."""
    sec = (ns // 1_000_000_000).tolist()
    nsec = (ns % 1_000_000_000).tolist()
    q = np.ascontiguousarray(to_xyzw(quat), dtype="<f8")
    raw = q.tobytes()
    nonzero = (q != 0).tolist()
    out = []
    varint = _varint
    sec_cache: dict[int, bytes] = {}
    for i, (s, n) in enumerate(zip(sec, nsec)):
        ts = sec_cache.get(s)
        if ts is None:
            ts = sec_cache[s] = (b"\x08" + varint(s)) if s else b""
        ts = ts + (b"\x10" + varint(n) if n else b"")
        base = i * 32
        nz = nonzero[i]
        if nz[0] and nz[1] and nz[2] and nz[3]:
            rot = (b"\x2a\x24\x09" + raw[base:base + 8] + b"\x11" + raw[base + 8:base + 16] + b"\x19"
                   + raw[base + 16:base + 24] + b"\x21" + raw[base + 24:base + 32])
        else:
            body = b"".join(bytes((tag,)) + raw[base + 8 * j:base + 8 * j + 8]
                            for j, tag in enumerate((0x09, 0x11, 0x19, 0x21)) if nz[j])
            rot = b"\x2a" + bytes((len(body),)) + body
        out.append(b"\x0a" + bytes((len(ts),)) + ts + _TF_FRAMES + rot)
    return out


def info_samples(seq: np.ndarray, t_s: np.ndarray) -> list[bytes]:
    """/imuscope `{"type":"sample","seq","t","rx":null,"health":null}` per row (t: the exact float)."""
    return [b'{"type":"sample","seq":%d,"t":%s,"rx":null,"health":null}' % (s, repr(t).encode())
            for s, t in zip(seq.tolist(), t_s.tolist())]
