"""MCAP files from elsewhere (written here with mcap-ros2-support's own writer, not ours) opened as a
user would: `replay:FILE.mcap[#/topic]`, `gateway export`, `gateway filter`
(gateway/outputs/mcap_reader.py, gateway/sources/replay.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from mcap.writer import CompressionType
from mcap_ros2.writer import Writer as Ros2Writer

from gateway.cli.export import run_export
from gateway.cli.filter import run_filter
from gateway.outputs.csv_recording import read_recording
from gateway.outputs.mcap_reader import McapReadError, imu_topics, read_imu
from gateway.sources import open_source
from gateway.sources.base import SourceError

# the definitions as rosbag2 writes them into a schema (comments dropped, as some tools do)
IMU_DEF = """std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[9] orientation_covariance
geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance
geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Quaternion
float64 x 0
float64 y 0
float64 z 0
float64 w 1
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
"""
MAG_DEF = """std_msgs/Header header
geometry_msgs/Vector3 magnetic_field
float64[9] magnetic_field_covariance
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
"""
STRING_DEF = "string data\n"
T0_NS = 1_700_000_000_000_000_000  # the robot's clock: Unix time
RATE_HZ = 200
UNKNOWN = [0.0] * 9
NONE = [-1.0] + [0.0] * 8


def stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def imu_msg(i: int, ns: int, *, orientation: bool = False, gyro: bool = True, frame: str = "imu_link") -> dict:
    a = (0.1 * math.sin(i / 10), 0.2, 9.81 + 0.01 * (i % 7))
    g = (0.01 * (i % 5), -0.02, 0.003 * i % 0.5)
    q = (math.cos(i / 400), 0.0, 0.0, math.sin(i / 400))  # w, x, y, z
    return {"header": {"stamp": stamp(ns), "frame_id": frame},
            "orientation": {"x": q[1], "y": q[2], "z": q[3], "w": q[0]} if orientation
            else {"x": 0.0, "y": 0.0, "z": 0.0, "w": 0.0},
            "orientation_covariance": UNKNOWN if orientation else NONE,
            "angular_velocity": {"x": g[0], "y": g[1], "z": g[2]} if gyro else {"x": 0.0, "y": 0.0, "z": 0.0},
            "angular_velocity_covariance": UNKNOWN if gyro else NONE,
            "linear_acceleration": {"x": a[0], "y": a[1], "z": a[2]},
            "linear_acceleration_covariance": UNKNOWN}


def expected(i: int) -> tuple:
    m = imu_msg(i, 0, orientation=True)
    v = lambda d: (d["x"], d["y"], d["z"])  # noqa: E731
    o = m["orientation"]
    return v(m["linear_acceleration"]), v(m["angular_velocity"]), (o["w"], o["x"], o["y"], o["z"])


def write_foreign(path, n: int = 400, *, topics=("/robot/imu",), mag: bool = True, chunk_size: int = 1 << 20,
                  orientation: bool = False, gyro: bool = True, order=None, stamps=None):
    """A ROS 2 style bag: IMU topics at RATE_HZ, a magnetometer at a quarter of it, a string topic
    and an odometry-ish chatter interleaved. `order`: the indices in write order; `stamps`: ns per i."""
    with open(path, "wb") as f:
        w = Ros2Writer(f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        imu_schema = w.register_msgdef("sensor_msgs/msg/Imu", IMU_DEF)
        mag_schema = w.register_msgdef("sensor_msgs/msg/MagneticField", MAG_DEF)
        str_schema = w.register_msgdef("std_msgs/msg/String", STRING_DEF)
        for i in (order if order is not None else range(n)):
            ns = T0_NS + i * (1_000_000_000 // RATE_HZ)
            header_ns = stamps[i] if stamps is not None else ns
            w.write_message("/chatter", str_schema, {"data": f"hello {i}"}, log_time=ns)
            for k, topic in enumerate(topics):
                w.write_message(topic, imu_schema, imu_msg(i + 1000 * k, header_ns, orientation=orientation,
                                                           gyro=gyro), log_time=ns)
            if mag and i % 4 == 0:
                w.write_message("/robot/mag", mag_schema,
                                {"header": {"stamp": stamp(header_ns), "frame_id": "imu_link"},
                                 "magnetic_field": {"x": 2.1e-5, "y": -4e-6, "z": -4.35e-5},
                                 "magnetic_field_covariance": UNKNOWN}, log_time=ns)
        w.finish()


def loaded(spec: str):
    source, _ = open_source(spec)
    arrays = source.load()
    return source, arrays


def test_other_topics_interleaved_replay_every_imu_row_with_its_magnetometer(tmp_path):
    path = tmp_path / "robot.mcap"
    write_foreign(path)
    source, arrays = loaded(f"replay:{path}")
    assert len(arrays) == 400 and arrays.all_raw
    assert source.sends_fused_quaternions is False and source.rate_hz == pytest.approx(RATE_HZ)
    t = arrays.t_s
    assert t[0] == pytest.approx(T0_NS / 1e9) and (np.diff(t) > 0).all()
    for i in (0, 1, 199, 399):
        a, g, _ = expected(i)
        assert tuple(arrays.accel_mps2[i]) == a and tuple(arrays.gyro_radps[i]) == g
    mag_rows = np.flatnonzero(~np.isnan(arrays.mag_uT[:, 0]))
    assert list(mag_rows) == list(range(0, 400, 4))  # each reading on its own row, none repeated
    assert tuple(arrays.mag_uT[0]) == (21.0, -4.0, -43.5)  # tesla -> the short uT value back
    assert source.stats()["format"] == "mcap" and source.stats()["notes"] == []


def test_two_imu_topics_one_is_picked_with_a_line_and_the_other_by_name(tmp_path):
    path = tmp_path / "two.mcap"
    write_foreign(path, 100, topics=("/left/imu", "/right/imu"))
    assert imu_topics(path) == ["/left/imu", "/right/imu"]
    source, arrays = loaded(f"replay:{path}")
    assert source.topic == "/left/imu" and len(arrays) == 100
    assert any("/left/imu, /right/imu" in n and "#/TOPIC" in n for n in source.notes)
    source, arrays = loaded(f"replay:{path}#/right/imu@2")
    assert source.topic == "/right/imu" and source.speed == 2
    assert tuple(arrays.accel_mps2[5]) == expected(1005)[0]
    with pytest.raises(SourceError, match=r"no sensor_msgs/msg/Imu topic /nope \(IMU topics: /left/imu, /right/imu\)"):
        open_source(f"replay:{path}#/nope")


def test_out_of_order_chunks_play_in_log_time_order(tmp_path):
    path = tmp_path / "shuffled.mcap"
    order = list(range(200, 400)) + list(range(0, 200))  # the second half's chunks come first
    write_foreign(path, order=order, chunk_size=4096, mag=False)
    imu = read_imu(path)
    assert len(imu) == 400 and (np.diff(imu.t_s) > 0).all()
    assert tuple(imu.accel_mps2[0]) == expected(0)[0] and tuple(imu.accel_mps2[399]) == expected(399)[0]
    assert any("log-time order" in n for n in imu.notes)


def test_a_file_cut_mid_chunk_replays_its_readable_part_and_says_so(tmp_path):
    path = tmp_path / "cut.mcap"
    write_foreign(path, 2000, chunk_size=8192, mag=False)
    data = path.read_bytes()
    whole = len(read_imu(path))
    path.write_bytes(data[:len(data) // 2 + 100])
    source, arrays = loaded(f"replay:{path}")
    assert 0 < len(arrays) < whole and (np.diff(arrays.t_s) > 0).all()
    assert tuple(arrays.accel_mps2[10]) == expected(10)[0]
    note = [n for n in source.notes if "cut off" in n]
    assert len(note) == 1 and "recovered" in note[0]
    out = tmp_path / "cut.csv"
    assert run_export([str(path), "-o", str(out)]) == 0
    assert len(list(read_recording(out))) == len(arrays)


def test_header_stamps_jumping_back_skip_the_rows_after_with_one_line(tmp_path):
    path = tmp_path / "jump.mcap"
    step = 1_000_000_000 // RATE_HZ
    stamps = [T0_NS + i * step for i in range(100)] + [T0_NS + (50 + i) * step for i in range(100)]
    write_foreign(path, 200, stamps=stamps, mag=False)
    imu = read_imu(path)
    # rows 100..148 go back to times already played: skipped; from 149 on (row 99's time) it goes on
    assert len(imu) == 100 + 51 and imu.refused == 49
    assert (np.diff(imu.t_s) >= 0).all()
    lines = [n for n in imu.notes if "stamps go back" in n]
    assert len(lines) == 1 and "49 rows skipped" in lines[0]


def test_an_imu_with_orientation_replays_fused_and_filter_reruns_its_raw_fields(tmp_path):
    path = tmp_path / "fused.mcap"
    write_foreign(path, 200, orientation=True)
    source, arrays = loaded(f"replay:{path}")
    assert source.sends_fused_quaternions is True and not arrays.all_raw
    s = arrays.sample(7)
    assert s.quat == expected(7)[2]  # the file's orientation plays; its raw values go along for the charts
    assert s.accel_mps2 == expected(7)[0] and s.gyro_radps == expected(7)[1]
    assert arrays.refiltered().all_raw and arrays.refiltered().sample(7).quat is None
    out = tmp_path / "refiltered.csv"
    assert run_filter([str(path), "-o", str(out), "--filter", "vqf"]) == 0
    rows = out.read_text().splitlines()
    assert rows[0] == "t,qw,qx,qy,qz" and len(rows) == 201
    q = [float(v) for v in rows[-1].split(",")[1:]]
    assert abs(sum(v * v for v in q) - 1) < 1e-6 and q != list(expected(199)[2])  # the filter's, not the file's


def test_angular_velocity_marked_unknown_is_said_not_played_as_zeros(tmp_path, capsys):
    path = tmp_path / "nogyro.mcap"
    write_foreign(path, 100, orientation=True, gyro=False)
    source, arrays = loaded(f"replay:{path}")
    assert source.sends_fused_quaternions is True
    assert all(arrays.sample(i).gyro_radps is None for i in range(100))
    lines = [n for n in source.notes if "angular velocity marked unknown" in n]
    assert len(lines) == 1 and "100 of 100" in lines[0]
    out = tmp_path / "nogyro.csv"
    assert run_export([str(path), "-o", str(out)]) == 0
    sample, q = next(read_recording(out))
    assert sample.gyro_radps is None and sample.accel_mps2 is None and q == expected(0)[2]
    assert run_filter([str(path), "-o", str(tmp_path / "f.csv")]) == 2
    assert "no accelerometer/gyro values to filter" in capsys.readouterr().err

    path2 = tmp_path / "nothing.mcap"  # no gyro, no orientation: nothing to play
    write_foreign(path2, 20, orientation=False, gyro=False)
    with pytest.raises(SourceError, match="no usable sample"):
        open_source(f"replay:{path2}")


def test_a_file_without_an_imu_topic_is_one_line(tmp_path):
    path = tmp_path / "chatter.mcap"
    with open(path, "wb") as f:
        w = Ros2Writer(f)
        schema = w.register_msgdef("std_msgs/msg/String", STRING_DEF)
        w.write_message("/chatter", schema, {"data": "hi"}, log_time=1)
        w.finish()
    with pytest.raises(McapReadError, match="no sensor_msgs/msg/Imu topic"):
        read_imu(path)


def test_filter_writes_exact_floats_to_csv_and_the_recording_with_its_orientation_to_mcap(tmp_path):
    from gateway.filters import make_filter
    from gateway.outputs.csv_recording import read_table

    src = tmp_path / "robot.mcap"
    write_foreign(src, 300)
    imu = read_imu(src)
    q = np.asarray(make_filter("vqf").run_batch(imu.t_s, imu.gyro_radps, imu.accel_mps2, imu.mag_uT))
    out = tmp_path / "q.csv"
    assert run_filter([str(src), "-o", str(out), "--filter", "vqf"]) == 0
    rows = np.array([[float(v) for v in line.split(",")] for line in out.read_text().splitlines()[1:]])
    assert (rows[:, 0] == imu.t_s).all() and (rows[:, 1:] == q).all()  # the very floats, not 9 digits
    back = tmp_path / "refiltered.mcap"
    assert run_filter([str(src), "-o", str(back), "--filter", "vqf"]) == 0
    again = read_imu(back)
    assert again.ours and (again.t_s == imu.t_s).all() and (again.quat == q).all()
    assert (again.accel_mps2 == imu.accel_mps2).all()
    assert np.allclose(again.mag_uT, imu.mag_uT, rtol=1e-15, atol=0, equal_nan=True)
    csv_back = tmp_path / "back.csv"
    assert run_export([str(back), "-o", str(csv_back)]) == 0
    assert (read_table(csv_back)[:, 10:14] == q).all()
