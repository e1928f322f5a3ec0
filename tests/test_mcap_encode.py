"""The block encoders (gateway/outputs/mcap_encode.py) message for message against the encoders made
for each format: mcap-ros2-support's CDR encoder (decoded back with its decoder), the foxglove-sdk's
FrameTransform and json for /imuscope. Stamps cover every varint length, quaternions zeros and -0.0."""

from __future__ import annotations

import json

import numpy as np
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from gateway.outputs import mcap_encode
from gateway.outputs.mcap_recording import (IMU_MSGDEF, IMU_TYPE, MAG_MSGDEF, MAG_TYPE, frame_transform, imu_message,
                                            mag_message, ros2_encoder, tesla)

# stamps: 0, sub-second, each varint length of sec and nsec (1..5 bytes), the int32 end
T_S = [0.0, 1e-9, 5e-8, 1.5e-6, 0.000127, 0.5, 1.0, 127.000000127, 128.25, 16383.999999999, 16384.0,
       2097152.5, 268435456.000016384, 2147483646.999999, 3601.0000001, 0.0025]


def _quats(n: int) -> np.ndarray:
    rng = np.random.default_rng(5)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    q[1] = (1.0, 0.0, 0.0, 0.0)
    q[2] = (0.0, -0.0, 1.0, 0.0)
    q[3] = (0.5, 0.5, -0.5, 0.5)
    q[4] = (-0.0, 0.0, 0.0, -1.0)
    q[5, 2] = 0.0
    return q


def test_frame_transforms_are_the_sdks_bytes():
    t = np.array(T_S)
    ns = mcap_encode.stamps_ns(t)
    q = _quats(len(t))
    got = mcap_encode.frame_transforms(ns, q)
    assert got == [frame_transform(float(ti), tuple(qi)).encode() for ti, qi in zip(t.tolist(), q.tolist())]
    # one block with a single message length takes the other path: the same bytes
    same = np.full(6, 300.5)
    assert mcap_encode.frame_transforms(mcap_encode.stamps_ns(same), q[6:12]) == \
        [frame_transform(300.5, tuple(qi)).encode() for qi in q[6:12].tolist()]
    assert mcap_encode.frame_transforms(ns[:0], q[:0]) == []  # a block without orientation


def test_imu_and_mag_cdr_are_mcap_ros2_supports_bytes_and_decode_to_the_values():
    t = np.array(T_S)
    n = len(t)
    ns = mcap_encode.stamps_ns(t)
    rng = np.random.default_rng(7)
    accel, gyro, mag_uT = rng.normal(size=(n, 3)) * 9.8, rng.normal(size=(n, 3)), rng.normal(size=(n, 3)) * 40
    q = _quats(n)
    accel[3] = gyro[3] = np.nan  # a fused-only row
    q[4] = np.nan  # no orientation
    encode_imu, encode_mag = ros2_encoder(IMU_TYPE, IMU_MSGDEF), ros2_encoder(MAG_TYPE, MAG_MSGDEF)
    imu = mcap_encode.imu_cdr(ns, accel, gyro, q)
    mag = mcap_encode.mag_cdr(ns, mag_uT / 1e6)

    def vec(v):
        return None if np.isnan(v[0]) else tuple(v)
    assert imu == [encode_imu(imu_message(float(t[i]), vec(accel[i]), vec(gyro[i]), vec(q[i]))) for i in range(n)]
    assert mag == [encode_mag(mag_message(float(t[i]), tuple(mag_uT[i]))) for i in range(n)]

    def decoder(name, msgdef):
        return DecoderFactory().decoder_for("cdr", Schema(id=1, name=name, encoding="ros2msg", data=msgdef.encode()))
    decode_imu, decode_mag = decoder(IMU_TYPE, IMU_MSGDEF), decoder(MAG_TYPE, MAG_MSGDEF)
    for i in (0, 5, n - 1):
        m = decode_imu(imu[i])
        assert m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec == ns[i]
        assert (m.linear_acceleration.x, m.angular_velocity.z) == (accel[i, 0], gyro[i, 2])
        assert (m.orientation.w, m.orientation.x) == (q[i, 0], q[i, 1])
        assert decode_mag(mag[i]).magnetic_field.y == tesla(tuple(mag_uT[i]))[1]
    m = decode_imu(imu[3])
    assert m.linear_acceleration_covariance[0] == -1 and m.angular_velocity_covariance[0] == -1
    assert decode_imu(imu[4]).orientation_covariance[0] == -1


def test_info_samples_are_the_json_of_the_exact_times():
    t = np.array(T_S + [1e-5, 1e16, 123456.78901234567])
    got = mcap_encode.info_samples(np.arange(40, 40 + len(t)), t)
    assert [json.loads(b) for b in got] == [
        {"type": "sample", "seq": 40 + i, "t": ti, "rx": None, "health": None} for i, ti in enumerate(t.tolist())]
    assert [json.loads(b)["t"] for b in got] == t.tolist()  # the very floats
    assert mcap_encode.info_samples(np.arange(0), np.array([])) == []
