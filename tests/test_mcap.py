"""MCAP recording and export (gateway/outputs/mcap_recording.py, gateway/cli/export.py) and the live
Foxglove WebSocket stream (gateway/outputs/foxglove_live.py), checked with the `mcap` reader, the ROS 2
decoder (mcap_ros2) and a Foxglove WebSocket client written here from the protocol's spec."""

from __future__ import annotations

import asyncio
import json
import math
import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from websockets.asyncio.client import connect

from conftest import ROOT, timeout_s
from gateway.cli.export import run_export
from gateway.outputs.foxglove_live import FoxgloveLive, FoxgloveOutput, check_share, listen_address
from gateway.outputs.mcap_recording import (IMU_TYPE, MAG_TYPE, McapRecorder, McapRows, frame_transform_schema,
                                    open_recorder, stamp)
from gateway.filters import make_filter
from gateway.outputs.csv_recording import CsvRecorder, RecordingError, read_recording
from gateway.sources.simulator import Simulator
from gateway.sources import open_source
from gateway_harness import collect_samples, running_gateway, samples_of

IMU_FIELDS = [("std_msgs/Header", "header"), ("geometry_msgs/Quaternion", "orientation"),
              ("float64[9]", "orientation_covariance"), ("geometry_msgs/Vector3", "angular_velocity"),
              ("float64[9]", "angular_velocity_covariance"), ("geometry_msgs/Vector3", "linear_acceleration"),
              ("float64[9]", "linear_acceleration_covariance")]
MAG_FIELDS = [("std_msgs/Header", "header"), ("geometry_msgs/Vector3", "magnetic_field"),
              ("float64[9]", "magnetic_field_covariance")]
DEPENDENCIES = {"std_msgs/Header": [("builtin_interfaces/Time", "stamp"), ("string", "frame_id")],
                "builtin_interfaces/Time": [("int32", "sec"), ("uint32", "nanosec")],
                "geometry_msgs/Quaternion": [("float64", "x"), ("float64", "y"), ("float64", "z"), ("float64", "w")],
                "geometry_msgs/Vector3": [("float64", "x"), ("float64", "y"), ("float64", "z")]}
FRAME_TRANSFORM_FIELDS = [(1, "timestamp"), (2, "parent_frame_id"), (3, "child_frame_id"), (4, "translation"),
                          (5, "rotation")]


# -- helpers ------------------------------------------------------------------------------------

def write_sim_csv(path: Path, seconds: float, rate_hz: float = 400.0, filter_name: str = "vqf") -> list:
    """A CSV v1 recording of the simulator with a filter's orientation; returns its (sample, q) rows."""
    f = make_filter(filter_name)
    rows = []
    with CsvRecorder(path) as rec:
        for s in Simulator("motion", rate_hz, seed=3).samples(seconds):
            q = f.update(s.t_s, s.gyro_radps, s.accel_mps2, s.mag_uT)
            rec.write(s, q)
            rows.append((s, q))
    return list(read_recording(path))


def ros2_fields(msgdef: str) -> dict[str, list[tuple[str, str]]]:
    """{type: [(field type, name)]} of a ROS 2 schema with its `MSG:` dependencies."""
    out, name = {}, None
    for section in msgdef.split("=" * 80):
        lines = [line.split("#", 1)[0].strip() for line in section.strip().splitlines()]
        if lines and lines[0].startswith("MSG:"):
            name, lines = lines[0].split()[1], lines[1:]
        out[name] = [tuple(line.split()[:2]) for line in lines if line]
    return out


def decoded_by_topic(path: Path) -> dict[str, list]:
    """Every message of an MCAP, decoded: CDR by mcap_ros2, JSON by json; /tf left as bytes."""
    out: dict[str, list] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.message_encoding == "cdr":
                decoded = DecoderFactory().decoder_for("cdr", schema)(message.data)
            elif channel.message_encoding == "json":
                decoded = json.loads(message.data)
            else:
                decoded = message.data
            out.setdefault(channel.topic, []).append(decoded)
    return out


def protobuf_fields(data: bytes) -> list[tuple[int, int, object]]:
    """(field number, wire type, value) of one protobuf message (varint, fixed64, bytes)."""
    out, i = [], 0
    while i < len(data):
        key, i = _varint(data, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(data, i)
        elif wire == 1:
            value, i = struct.unpack_from("<d", data, i)[0], i + 8
        elif wire == 2:
            length, i = _varint(data, i)
            value, i = data[i:i + length], i + length
        else:
            raise AssertionError(f"wire type {wire}")
        out.append((number, wire, value))
    return out


def _varint(data: bytes, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        b = data[i]
        i += 1
        value |= (b & 0x7F) << shift
        shift += 7
        if b < 0x80:
            return value, i


def descriptor_fields(file_descriptor_set: bytes, message: str) -> list[tuple[int, str]]:
    """[(number, name)] of a message type in a FileDescriptorSet (descriptor.proto numbers)."""
    for _, _, file_proto in protobuf_fields(file_descriptor_set):  # field 1: FileDescriptorProto
        for number, _, value in protobuf_fields(file_proto):
            if number != 4:  # message_type
                continue
            parts = protobuf_fields(value)
            if dict((n, v) for n, _, v in parts if n == 1).get(1) != message.encode():
                continue
            fields = []
            for n, _, field in parts:
                if n == 2:
                    f = {fn: fv for fn, _, fv in protobuf_fields(field)}
                    fields.append((f[3], f[1].decode()))
            return sorted(fields)
    raise AssertionError(f"{message} not in the descriptor set")


def decode_frame_transform(data: bytes) -> dict:
    f = {n: v for n, _, v in protobuf_fields(data)}
    rotation = {n: v for n, _, v in protobuf_fields(f.get(5, b""))}
    ts = {n: v for n, _, v in protobuf_fields(f.get(1, b""))}
    return {"sec": ts.get(1, 0), "nsec": ts.get(2, 0), "parent": f[2].decode(), "child": f[3].decode(),
            "xyzw": tuple(rotation.get(k, 0.0) for k in (1, 2, 3, 4))}


def assert_imu_matches(imu, sample, q) -> None:
    """One decoded sensor_msgs/msg/Imu against a CSV row (exact floats)."""
    assert (imu.linear_acceleration.x, imu.linear_acceleration.y, imu.linear_acceleration.z) == sample.accel_mps2
    assert (imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z) == sample.gyro_radps
    o = imu.orientation
    assert (o.w, o.x, o.y, o.z) == tuple(q)
    assert list(imu.orientation_covariance) == [0.0] * 9  # known estimate, covariance unknown
    assert list(imu.linear_acceleration_covariance) == [0.0] * 9
    assert imu.header.frame_id == "board"
    assert abs(imu.header.stamp.sec + imu.header.stamp.nanosec * 1e-9 - sample.t_s) <= 1e-9


def assert_rows_equal(got, expected) -> None:
    """(sample, q) rows equal; magnetometer within one unit in the last place (uT -> T -> uT)."""
    assert len(got) == len(expected) > 0
    for (s, q), (e, eq) in zip(got, expected):
        assert (s.t_s, s.accel_mps2, s.gyro_radps, q) == (e.t_s, e.accel_mps2, e.gyro_radps, eq)
        assert (s.mag_uT is None) == (e.mag_uT is None)
        if e.mag_uT is not None:
            assert all(abs(a - b) <= math.ulp(b) for a, b in zip(s.mag_uT, e.mag_uT)), (s.mag_uT, e.mag_uT)


class Tee:
    """Two recorders fed by one gateway: the CSV and the MCAP of the same samples."""

    def __init__(self, *recorders) -> None:
        self.recorders = recorders
        self.path = recorders[0].path

    def write(self, sample, q, message=None) -> None:
        for r in self.recorders:
            r.write(sample, q, message)

    def close(self) -> None:
        for r in self.recorders:
            r.close()


# -- recorder -----------------------------------------------------------------------------------

def test_open_recorder_picks_the_format_by_extension_and_never_overwrites(tmp_path):
    mcap_rec = open_recorder(tmp_path / "a.MCAP")
    csv_rec = open_recorder(tmp_path / "a.csv")
    assert isinstance(mcap_rec, McapRecorder) and isinstance(csv_rec, CsvRecorder)
    mcap_rec.close()
    csv_rec.close()
    with pytest.raises(RecordingError, match="already exists"):
        open_recorder(tmp_path / "a.MCAP")
    with pytest.raises(RecordingError, match="cannot create"):
        open_recorder(tmp_path / "missing-dir" / "b.mcap")
    open_recorder(tmp_path / "a.MCAP", overwrite=True).close()


def test_schemas_are_the_published_ones(tmp_path):
    path = tmp_path / "s.mcap"
    with McapRecorder(path, live=False) as rec:
        s = next(iter(Simulator("motion", 100, seed=1).samples(0.01)))
        rec.write(s, (1.0, 0.0, 0.0, 0.0))
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    schemas = {s.name: s for s in summary.schemas.values()}
    channels = {c.topic: (c.message_encoding, summary.schemas[c.schema_id].name) for c in summary.channels.values()}
    assert channels == {"/imu": ("cdr", IMU_TYPE), "/mag": ("cdr", MAG_TYPE),
                        "/tf": ("protobuf", "foxglove.FrameTransform"), "/imuscope": ("json", "imuscope.Info")}
    imu = ros2_fields(schemas[IMU_TYPE].data.decode())
    mag = ros2_fields(schemas[MAG_TYPE].data.decode())
    assert schemas[IMU_TYPE].encoding == schemas[MAG_TYPE].encoding == "ros2msg"
    assert imu[None] == IMU_FIELDS and mag[None] == MAG_FIELDS
    for name, fields in DEPENDENCIES.items():
        assert imu[name] == fields
        if name != "geometry_msgs/Quaternion":
            assert mag[name] == fields
    tf = schemas["foxglove.FrameTransform"]
    assert tf.encoding == "protobuf" and tf.data == frame_transform_schema().data  # the sdk's own
    assert descriptor_fields(tf.data, "FrameTransform") == FRAME_TRANSFORM_FIELDS
    info = json.loads(schemas["imuscope.Info"].data)
    assert {"seq", "t", "rx", "health", "filter", "calibration", "source"} <= set(info["properties"])


def test_covariances_say_what_the_source_does_not_provide(tmp_path):
    from gateway.sample import ImuSample
    path = tmp_path / "fused.mcap"
    with McapRecorder(path, live=False) as rec:
        rec.write(ImuSample(t_s=1.5, quat=(0.5, 0.5, 0.5, 0.5)), (0.5, 0.5, 0.5, 0.5))  # fused upstream
        rec.write(ImuSample(t_s=2.0, accel_mps2=(0.0, 0.0, 9.8), gyro_radps=(0.0, 0.0, 0.1)), None)  # no q
    topics = decoded_by_topic(path)
    fused, no_q = topics["/imu"]
    assert fused.angular_velocity_covariance[0] == fused.linear_acceleration_covariance[0] == -1
    assert list(fused.orientation_covariance) == [0.0] * 9
    assert no_q.orientation_covariance[0] == -1 and list(no_q.angular_velocity_covariance) == [0.0] * 9
    assert "/mag" not in topics and len(topics["/tf"]) == 1  # no magnetometer, one orientation
    rows = list(McapRows(path))
    assert rows[0][0].quat == (0.5, 0.5, 0.5, 0.5) and rows[0][0].accel_mps2 is None
    assert rows[1][1] is None and rows[1][0].gyro_radps == (0.0, 0.0, 0.1)


@pytest.mark.slow
async def test_mcap_written_live_equals_the_csv_of_the_same_samples(tmp_path):
    csv_path, mcap_path = tmp_path / "live.csv", tmp_path / "live.mcap"
    recorder = Tee(CsvRecorder(csv_path), McapRecorder(mcap_path))
    async with running_gateway(open_source("sim@400")[0], filter_name="vqf", recorder=recorder) as gateway:
        recorder.recorders[1].bind(gateway.pipeline, gateway.source.describe())
        await collect_samples(gateway.url, 400, timeout=timeout_s(10))
    recorder.close()
    rows = list(read_recording(csv_path))
    topics = decoded_by_topic(mcap_path)
    assert len(rows) >= 400 and len(topics["/imu"]) == len(rows) == len(topics["/mag"]) == len(topics["/tf"])
    info = [m for m in topics["/imuscope"] if m["type"] == "sample"]
    config = [m for m in topics["/imuscope"] if m["type"] == "config"]
    assert config[0]["filter"]["name"] == "vqf" and config[0]["source"]["kind"] == "sim"
    for imu, mag, tf, meta, (sample, q) in zip(topics["/imu"], topics["/mag"], topics["/tf"], info, rows):
        assert_imu_matches(imu, sample, q)
        field = (mag.magnetic_field.x, mag.magnetic_field.y, mag.magnetic_field.z)
        assert all(math.isclose(f * 1e6, m, rel_tol=1e-15) for f, m in zip(field, sample.mag_uT))
        transform = decode_frame_transform(tf)
        assert (transform["parent"], transform["child"]) == ("world", "board")
        assert transform["xyzw"] == (q[1], q[2], q[3], q[0])
        assert meta["t"] == sample.t_s and meta["rx"] > 1e9 and set(meta["health"]) >= {"at_rest"}
    assert [m["seq"] for m in info] == list(range(info[0]["seq"], info[0]["seq"] + len(info)))
    assert_rows_equal(list(McapRows(mcap_path)), rows)


async def test_a_live_mcap_of_a_fused_serial_stream_says_no_filter_ran(tmp_path, pty_port):
    """The source's format event is the one "fused" flag: the recording's config follows it."""
    from gateway.sources.serial_port import SerialSource
    master, path = pty_port
    recorder = McapRecorder(tmp_path / "fused.mcap")
    async with running_gateway(SerialSource(path, 115200), filter_name="vqf", recorder=recorder) as gateway:
        recorder.bind(gateway.pipeline, gateway.source.describe())
        assert gateway.pipeline.source_sends_fused is None  # not known before the first bytes
        async with connect(gateway.url) as ws:
            await ws.recv()  # hello
            os.write(master, b"0.71 0.71 0.00 0.00\r\n" * 5)
            got = []
            async with asyncio.timeout(timeout_s(5)):
                while len(got) < 5:
                    got += samples_of(json.loads(await ws.recv()))
        assert gateway.pipeline.source_sends_fused is True
    recorder.close()
    topics = decoded_by_topic(tmp_path / "fused.mcap")
    configs = [m for m in topics["/imuscope"] if m["type"] == "config"]
    assert configs and all(c["filter"] is None for c in configs) and len(topics["/imu"]) == 5


# -- export -------------------------------------------------------------------------------------

@pytest.mark.slow
def test_export_csv_to_mcap_and_back_keeps_every_value(tmp_path, capsys):
    src = tmp_path / "in.csv"
    rows = write_sim_csv(src, 20)
    assert run_export([str(src), "-o", str(tmp_path / "out.mcap")]) == 0
    assert "8,000 rows" in capsys.readouterr().err
    topics = decoded_by_topic(tmp_path / "out.mcap")
    assert len(topics["/imu"]) == len(rows) == 8000
    for imu, (sample, q) in zip(topics["/imu"], rows):
        assert_imu_matches(imu, sample, q)
    assert not (tmp_path / "out.mcap.partial").exists()
    assert run_export([str(tmp_path / "out.mcap"), "-o", str(tmp_path / "back.csv")]) == 0
    back_text = (tmp_path / "back.csv").read_text().splitlines()
    src_text = src.read_text().splitlines()
    assert back_text[0] == src_text[0]
    # the columns that are float64 in the MCAP come back as the same floats, bit for bit ("0" for "0.0" is
    # pyarrow's form); mag (uT -> T -> uT) to 1 ulp
    def float64_columns(line: str) -> list:
        cells = line.split(",")
        return [c and struct.pack("<d", float(c)) for c in cells[:7] + cells[10:]]
    assert [float64_columns(line) for line in back_text[1:]] == [float64_columns(line) for line in src_text[1:]]
    assert_rows_equal(list(read_recording(tmp_path / "back.csv")), rows)


def test_export_round_trips_short_magnetometer_values_exactly(tmp_path):
    src = tmp_path / "short.csv"
    src.write_text("t,ax,ay,az,gx,gy,gz,mx,my,mz,qw,qx,qy,qz\n"
                   "0.0,0.1,0.2,9.8,0.01,0.02,0.03,23.45,-4.1,-41.125,1.0,0.0,0.0,0.0\n"
                   "0.01,0.1,0.2,9.8,0.01,0.02,0.03,,,,1.0,0.0,0.0,0.0\n")
    assert run_export([str(src), "-o", str(tmp_path / "s.mcap")]) == 0
    assert run_export([str(tmp_path / "s.mcap"), "-o", str(tmp_path / "s.csv")]) == 0
    back, original = ([line.split(",") for line in f.read_text().splitlines()] for f in (tmp_path / "s.csv", src))
    assert back[0] == original[0] and len(back) == len(original) == 3
    for row, row_src in zip(back[1:], original[1:]):  # the same floats ("1" for "1.0" is pyarrow's form)
        assert [c and struct.pack("<d", float(c)) for c in row] == [c and struct.pack("<d", float(c)) for c in row_src]
        assert row[7:10] == row_src[7:10]  # the magnetometer's short decimals digit for digit (uT -> T -> uT)


def test_export_refuses_a_time_beyond_a_ros2_stamp_in_one_line(tmp_path, capsys):
    src = tmp_path / "far.csv"
    src.write_text("t,ax,ay,az,gx,gy,gz,mx,my,mz\n"
                   "2147483647.5,0.1,0.2,9.8,0.01,0.02,0.03,,,\n"
                   "2147483648.0,0.1,0.2,9.8,0.01,0.02,0.03,,,\n")
    assert run_export([str(src), "-o", str(tmp_path / "far.mcap")]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "beyond what a ROS 2 stamp holds" in err and "2147483648.0 s" in err
    assert not (tmp_path / "far.mcap").exists() and not (tmp_path / "far.mcap.partial").exists()


@pytest.mark.parametrize("args, message", [
    (["in.csv", "-o", "out.txt"], "extensions give the direction"),
    (["missing.csv", "-o", "out.mcap"], "no such file"),
    (["in.csv", "-o", "exists.mcap"], "already exists"),
    (["in.csv"], "required"),
])
def test_export_bad_arguments_give_one_line_and_status_2(tmp_path, args, message):
    (tmp_path / "in.csv").write_text("t,ax,ay,az,gx,gy,gz,mx,my,mz\n")
    (tmp_path / "exists.mcap").write_bytes(b"")
    proc = subprocess.run([sys.executable, "-m", "gateway.cli.export", *args], cwd=tmp_path,
                          capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and message in proc.stderr


def test_export_of_a_file_that_is_not_mcap_fails_with_one_line(tmp_path, capsys):
    (tmp_path / "bad.mcap").write_text("not an mcap\n")
    assert run_export([str(tmp_path / "bad.mcap"), "-o", str(tmp_path / "bad.csv")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not an MCAP file" in err[0]
    assert not (tmp_path / "bad.csv").exists() and not (tmp_path / "bad.csv.partial").exists()


def test_export_of_a_malformed_csv_names_the_line(tmp_path, capsys):
    (tmp_path / "m.csv").write_text("t,ax,ay,az,gx,gy,gz,mx,my,mz\n0.0,1,2,x,4,5,6,,,\n")
    assert run_export([str(tmp_path / "m.csv"), "-o", str(tmp_path / "m.mcap")]) == 1
    assert "m.csv:2: column az" in capsys.readouterr().err
    assert not (tmp_path / "m.mcap").exists() and not (tmp_path / "m.mcap.partial").exists()


RECORD_FOREVER = """
import sys
from pathlib import Path
from gateway.outputs.mcap_recording import McapRecorder
from gateway.sources.simulator import Simulator
path = Path(sys.argv[1])
rec = McapRecorder(path, chunk_bytes=64 * 1024)
announced = False
for sample in Simulator("motion", 400, seed=5).samples(3600):
    rec.write(sample, (1.0, 0.0, 0.0, 0.0))
    if not announced and path.stat().st_size > 300_000:
        print("chunks on disk", flush=True)
        announced = True
"""


def test_a_recorder_killed_mid_recording_leaves_an_mcap_readable_to_its_last_chunk(tmp_path):
    path = tmp_path / "broken.mcap"
    proc = subprocess.Popen([sys.executable, "-c", RECORD_FOREVER, str(path)], cwd=ROOT, stdout=subprocess.PIPE,
                            text=True)
    try:
        assert proc.stdout.readline().strip() == "chunks on disk"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout_s(10))
    # the mcap package's recovery path: the index at the end is missing, so the seeking reader fails;
    # a linear read (NonSeekingReader) yields every message of the complete chunks, then stops at the cut
    with open(path, "rb") as f, pytest.raises(McapError):
        make_reader(f).get_summary()
    messages = 0
    with open(path, "rb") as f, pytest.raises(EndOfFile):
        for _ in NonSeekingReader(f).iter_messages(log_time_order=False):
            messages += 1
    assert messages > 1000
    proc = subprocess.run([sys.executable, "-m", "gateway", "export", str(path), "-o", str(tmp_path / "out.csv")],
                          cwd=ROOT, capture_output=True, text=True) if _cli_has_export() else None
    if proc is None:  # until cli.py dispatches `export`: the same entry point
        proc = subprocess.run([sys.executable, "-m", "gateway.cli.export", str(path), "-o", str(tmp_path / "out.csv")],
                              cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "recovered" in proc.stderr and "cut off" in proc.stderr
    recovered = list(read_recording(tmp_path / "out.csv"))
    expected = [(s, (1.0, 0.0, 0.0, 0.0)) for s, _ in zip(Simulator("motion", 400, seed=5).samples(3600), recovered)]
    assert len(recovered) * 3 <= messages <= len(recovered) * 4 + 4  # /imu, /mag, /tf, /imuscope per row
    assert_rows_equal(recovered, expected)


def _cli_has_export() -> bool:
    return "export" in (ROOT / "gateway" / "cli" / "main.py").read_text()


# -- live Foxglove WebSocket --------------------------------------------------------------------

# foxglove-sdk >= 0.2x accepts only the new name of the same protocol, `foxglove.sdk.v1`; Foxglove
# and Lichtblick (since late 2025) offer both.
FOXGLOVE_SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


class FoxgloveClient:
    """The client side of `foxglove.websocket.v1` (ws-protocol docs/spec.md): serverInfo, advertise,
    subscribe, then binary messageData (opcode 1, uint32 subscription id, uint64 time, payload)."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.server_info: dict | None = None
        self.channels: dict[str, dict] = {}

    async def handshake(self, topics: set[str]) -> None:
        while self.server_info is None or not topics <= set(self.channels):
            message = await self.ws.recv()
            if isinstance(message, str):
                op = json.loads(message)
                if op["op"] == "serverInfo":
                    self.server_info = op
                elif op["op"] == "advertise":
                    self.channels.update({c["topic"]: c for c in op["channels"]})

    async def subscribe(self, topic: str, subscription_id: int) -> None:
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": subscription_id, "channelId": self.channels[topic]["id"]}]}))

    async def message_data(self) -> tuple[int, int, bytes]:
        while True:
            message = await self.ws.recv()
            if isinstance(message, bytes) and message[0] == 0x01:
                subscription_id, log_time = struct.unpack_from("<IQ", message, 1)
                return subscription_id, log_time, message[13:]


def foxglove_on_a_free_port(stream) -> FoxgloveOutput:
    """--foxglove 127.0.0.1:0 on the harness's stream (opened once its port is bound)."""
    return FoxgloveOutput(stream, "127.0.0.1", 0)


async def test_foxglove_client_gets_imu_messages_equal_to_what_ws_viewers_get():
    source = open_source("sim@100")[0]
    try:
        async with running_gateway(source, filter_name="vqf", features=[foxglove_on_a_free_port]) as gateway:
            port = gateway.feature("foxglove").port
            async with connect(f"ws://127.0.0.1:{port}", subprotocols=FOXGLOVE_SUBPROTOCOLS) as fws, \
                    connect(gateway.url) as viewer:
                assert fws.subprotocol in FOXGLOVE_SUBPROTOCOLS
                client = FoxgloveClient(fws)
                async with asyncio.timeout(timeout_s(10)):
                    await client.handshake({"/imu", "/mag", "/tf", "/imuscope"})
                imu_channel = client.channels["/imu"]
                assert (imu_channel["encoding"], imu_channel["schemaName"]) == ("cdr", IMU_TYPE)
                assert ros2_fields(imu_channel["schema"])[None] == IMU_FIELDS
                await client.subscribe("/imu", 7)
                decode = DecoderFactory().decoder_for("cdr", Schema(id=1, name=IMU_TYPE, encoding="ros2msg",
                                                                    data=imu_channel["schema"].encode()))
                ws_samples: dict[tuple[int, int], dict] = {}
                got = []
                async with asyncio.timeout(timeout_s(10)):
                    reader = asyncio.create_task(_collect_ws(viewer, ws_samples))
                    while len(got) < 50:
                        subscription_id, log_time, payload = await client.message_data()
                        assert subscription_id == 7
                        got.append((log_time, decode(payload)))
                    while not all(_key(imu) in ws_samples for _, imu in got):
                        await asyncio.sleep(0.01)  # wait on the condition: the viewer has them too
                    reader.cancel()
    finally:
        source.close()
    for log_time, imu in got:
        sample = ws_samples[_key(imu)]
        q = sample["q"]
        assert (imu.orientation.w, imu.orientation.x, imu.orientation.y, imu.orientation.z) == \
               (q["w"], q["x"], q["y"], q["z"])
        assert [imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z] == sample["gyro_radps"]
        assert [imu.linear_acceleration.x, imu.linear_acceleration.y, imu.linear_acceleration.z] == \
               sample["accel_mps2"]
        assert log_time == round(sample["rx"] * 1e9)


def _key(imu) -> tuple[int, int]:
    return imu.header.stamp.sec, imu.header.stamp.nanosec


async def _collect_ws(viewer, into: dict) -> None:
    while True:
        for sample in samples_of(json.loads(await viewer.recv())):
            s = stamp(sample["t"])
            into[(s["sec"], s["nanosec"])] = sample


def test_foxglove_live_encodes_nothing_without_subscribers():
    live = FoxgloveLive("127.0.0.1", 0)
    live.start()
    try:
        live.tap({"type": "sample", "seq": 0, "t": 0.0, "rx": time.time(), "q": {"w": 1, "x": 0, "y": 0, "z": 0},
                  "accel_mps2": [0, 0, 9.8], "gyro_radps": [0, 0, 0], "mag_uT": [20, 0, -40], "health": None})
        assert live.messages_logged == 0
    finally:
        live.stop()


def test_foxglove_address_parsing_and_share_rule():
    assert listen_address("8765") == ("127.0.0.1", 8765)
    assert listen_address("0.0.0.0:9000") == ("0.0.0.0", 9000)
    assert listen_address("[::1]:9000") == ("::1", 9000)
    with pytest.raises(Exception, match="HOST"):
        listen_address("abc")
    assert check_share(("127.0.0.1", 8765), share=True) is None
    assert check_share(("0.0.0.0", 8765), share=False) is None
    error = check_share(("0.0.0.0", 8765), share=True)
    assert error is not None and "\n" not in error and "token" in error


def test_foxglove_port_in_use_is_one_line_error():
    from gateway.outputs.foxglove_live import FoxgloveError
    first = FoxgloveLive("127.0.0.1", 0)
    port = first.start()
    try:
        with pytest.raises(FoxgloveError) as caught:
            FoxgloveLive("127.0.0.1", port).start()
        assert "\n" not in str(caught.value) and str(port) in str(caught.value)
    finally:
        first.stop()


async def test_a_shared_gateway_serves_foxglove_behind_its_tokens():
    """/foxglove on the gateway's port: no or a wrong token is refused like /ws; a viewer token
    gets the Foxglove protocol, relayed to the loopback server, /imu messages included."""
    from websockets.exceptions import InvalidStatus

    from gateway.serve.access import AccessPolicy
    access = AccessPolicy(share=True)
    source = open_source("sim@100")[0]
    try:
        async with running_gateway(source, access=access, features=[foxglove_on_a_free_port]) as gateway:
            url = gateway.url.removesuffix("/ws") + "/foxglove"
            for query in ("", "?token=wrong"):
                with pytest.raises(InvalidStatus) as refused:
                    async with connect(url + query, subprotocols=FOXGLOVE_SUBPROTOCOLS):
                        pass
                assert refused.value.response.status_code == 401
            async with connect(f"{url}?token={access.viewer_token}", subprotocols=FOXGLOVE_SUBPROTOCOLS) as fws:
                assert fws.subprotocol == "foxglove.sdk.v1"
                client = FoxgloveClient(fws)
                async with asyncio.timeout(timeout_s(10)):
                    await client.handshake({"/imu", "/tf"})
                    await client.subscribe("/imu", 3)
                    subscription_id, _, payload = await client.message_data()
            assert subscription_id == 3 and len(payload) > 100
    finally:
        source.close()


async def test_without_foxglove_the_route_answers_404():
    from websockets.exceptions import InvalidStatus
    async with running_gateway(open_source("sim@100")[0]) as gateway:
        with pytest.raises(InvalidStatus) as refused:
            async with connect(gateway.url.removesuffix("/ws") + "/foxglove", subprotocols=FOXGLOVE_SUBPROTOCOLS):
                pass
        assert refused.value.response.status_code == 404


def test_export_writes_the_messages_the_per_message_recorder_writes_byte_for_byte(tmp_path):
    """The block encoders (mcap_encode) against McapRecorder's one-at-a-time mcap-ros2-support and
    foxglove-sdk encoders: fused-only rows, rows without mag, a quaternion with zero components."""
    src = tmp_path / "in.csv"
    src.write_text("t,ax,ay,az,gx,gy,gz,mx,my,mz,qw,qx,qy,qz\n"
                   "0.0,0.1,0.2,9.8,0.01,0.02,0.03,23.45,-4.1,-41.125,1.0,0.0,0.0,0.0\n"
                   "0.0025,0.1,0.2,9.8,0.01,0.02,0.03,,,,0.5,0.5,-0.5,0.5\n"
                   "1.5,,,,,,,12.0,1.0,2.0,0.9,0.1,0.0,0.4\n"
                   "3601.0000001,0.3,-0.2,9.7,0.0,0.0,0.0,,,,,,,\n")
    write_sim_csv(tmp_path / "sim.csv", 2)
    (tmp_path / "raw.csv").write_text("t,ax,ay,az,gx,gy,gz,mx,my,mz\n"  # a sensor recording: no /tf at all
                                      "0.5,0.1,0.2,9.8,0.01,0.02,0.03,23.45,-4.1,-41.125\n"
                                      "0.75,0.1,0.2,9.8,0.01,0.02,0.03,,,\n")
    for name in ("in.csv", "sim.csv", "raw.csv"):
        out = tmp_path / (name + ".mcap")
        assert run_export([str(tmp_path / name), "-o", str(out)]) == 0
        ref = tmp_path / (name + ".ref.mcap")
        with McapRecorder(ref, live=False, flush_interval_s=None,
                          source={"kind": "recording", "spec": name, "description": "recording CSV v1"}) as rec:
            for sample, q in read_recording(tmp_path / name):
                rec.write(sample, q)

        def by_topic(path):
            out = {}
            with open(path, "rb") as f:
                for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
                    out.setdefault(channel.topic, []).append((message.log_time, message.data))
            return out
        got, expected = by_topic(out), by_topic(ref)
        assert sorted(got) == sorted(expected) == ["/imu", "/imuscope", "/mag"] + ["/tf"] * (name != "raw.csv")
        for topic in expected:
            assert got[topic] == expected[topic], topic
