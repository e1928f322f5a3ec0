"""Recording as MCAP (Foxglove, Lichtblick, Rerun and `ros2 bag` open it), and reading it back.

One sample becomes up to four messages, all with the same log time and MCAP `sequence`:

- `/imu`      ROS 2 `sensor_msgs/msg/Imu` (CDR): orientation = the fused quaternion in ROS order
              x, y, z, w, rotating the board frame into the ENU world frame (REP 103); angular
              velocity in rad/s; linear acceleration in m/s^2. Covariances are all zero ("unknown",
              as the message defines it); element 0 is -1 for a value the source does not provide
              (no gyro, no accelerometer, no orientation), whose fields are then zero.
- `/mag`      ROS 2 `sensor_msgs/msg/MagneticField` (CDR), tesla; only for samples with a reading.
- `/tf`       `foxglove.FrameTransform` (protobuf, the foxglove-sdk's published schema): world -> board,
              so Foxglove's 3D panel shows the board turning; only for samples with an orientation.
- `/imuscope` JSON: `{"type":"sample","seq","t","rx","health"}` per sample (t is the sensor time as
              the exact float; rx the gateway's Unix time or null), and `{"type":"config",...}`
              (filter name and parameters, calibration, source) at the start and whenever it changes.

Header stamps are the sensor time (device clock); the log time is the gateway's receive time when
known (live), else the sensor time. Values are what the CSV recorder writes: raw sensor values
(before calibration) with the orientation the primary filter computed (before tare).

Files are chunked (zstd) and streamed: a chunk holds whole samples and is closed at CHUNK_BYTES or
every FLUSH_INTERVAL_S, then handed to the OS, so a recorder killed mid-run loses at most the last
second; `mcap_reader.read_imu` reads such a file up to its last complete chunk and says where it stopped.
"""

from __future__ import annotations

import functools
import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mcap.well_known import MessageEncoding, SchemaEncoding

from .. import __version__
from .csv_recording import CsvRecorder, RecordingError, RecordingExists
from ..sample import ImuSample, Quaternion, Vector3
from ..quaternion import to_xyzw

TOPIC_IMU, TOPIC_MAG, TOPIC_TF, TOPIC_INFO = "/imu", "/mag", "/tf", "/imuscope"
FRAME_WORLD, FRAME_BOARD = "world", "board"
IMU_TYPE, MAG_TYPE = "sensor_msgs/msg/Imu", "sensor_msgs/msg/MagneticField"
INFO_SCHEMA_NAME = "imuscope.Info"
CHUNK_BYTES = 1024 * 1024  # uncompressed bytes in a chunk before it is closed
FIRST_CHUNK_ROWS = 1500  # export: rows of its first chunk (~700 bytes of records each; then from the chunks made)
FLUSH_INTERVAL_S = 1.0  # live recording: a chunk is closed and written at least this often
NOT_PROVIDED = (-1.0,) + (0.0,) * 8  # covariance element 0 = -1: "no estimate" (Imu.msg)
UNKNOWN = (0.0,) * 9  # all zero: "covariance unknown" (Imu.msg, MagneticField.msg)
UT_PER_T = 1e6
MAX_STAMP_NS = 2**31 * 1_000_000_000  # builtin_interfaces/Time: int32 seconds

# The ROS 2 message definitions as published (ros2/common_interfaces, rcl_interfaces), with their
# dependencies in the form rosbag2 writes into MCAP schemas. Comments shortened.
_SEP = "\n" + "=" * 80 + "\n"
_HEADER = ("MSG: std_msgs/Header\n"
           "# Standard metadata for higher-level stamped data types.\n"
           "builtin_interfaces/Time stamp\n"
           "string frame_id\n")
_TIME = ("MSG: builtin_interfaces/Time\n"
         "# This message communicates ROS Time, defined here:\n"
         "# https://design.ros2.org/articles/clock_and_time.html\n"
         "int32 sec\n"
         "uint32 nanosec\n")
_QUATERNION = ("MSG: geometry_msgs/Quaternion\n"
               "# This represents an orientation in free space in quaternion form.\n"
               "float64 x 0\n"
               "float64 y 0\n"
               "float64 z 0\n"
               "float64 w 1\n")
_VECTOR3 = ("MSG: geometry_msgs/Vector3\n"
            "# This represents a vector in free space.\n"
            "float64 x\n"
            "float64 y\n"
            "float64 z\n")
IMU_MSGDEF = (
    "# This is a message to hold data from an IMU (Inertial Measurement Unit)\n"
    "#\n"
    "# Accelerations should be in m/s^2 (not in g's), and rotational velocity should be in rad/sec\n"
    "#\n"
    "# A covariance matrix of all zeros will be interpreted as \"covariance unknown\"\n"
    "# If you have no estimate for one of the data elements, please set element 0 of the\n"
    "# associated covariance matrix to -1\n"
    "\n"
    "std_msgs/Header header\n"
    "\n"
    "geometry_msgs/Quaternion orientation\n"
    "float64[9] orientation_covariance # Row major about x, y, z axes\n"
    "\n"
    "geometry_msgs/Vector3 angular_velocity\n"
    "float64[9] angular_velocity_covariance # Row major about x, y, z axes\n"
    "\n"
    "geometry_msgs/Vector3 linear_acceleration\n"
    "float64[9] linear_acceleration_covariance # Row major x, y z\n"
    + _SEP + _HEADER + _SEP + _TIME + _SEP + _QUATERNION + _SEP + _VECTOR3)
MAG_MSGDEF = (
    "# Measurement of the Magnetic Field vector at a specific location.\n"
    "# magnetic_field: x, y, z components of the field vector in Tesla\n"
    "# magnetic_field_covariance: row major about x, y, z axes; 0 is interpreted as variance unknown\n"
    "\n"
    "std_msgs/Header header\n"
    "\n"
    "geometry_msgs/Vector3 magnetic_field\n"
    "float64[9] magnetic_field_covariance\n"
    + _SEP + _HEADER + _SEP + _TIME + _SEP + _VECTOR3)

INFO_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": INFO_SCHEMA_NAME,
    "description": "imuscope: what /imu, /mag and /tf do not carry. type 'sample' per sample, "
                   "'config' at the start and when the filter, calibration or source changes; "
                   "live only: 'status' (the source's state).",
    "type": "object",
    "properties": {
        "type": {"type": "string", "enum": ["sample", "config", "status"]},
        "seq": {"type": "integer", "description": "the stream's sample number (a gap is a lost sample)"},
        "t": {"type": "number", "description": "sensor time, s (the exact value; header stamps are rounded to ns)"},
        "rx": {"type": ["number", "null"], "description": "gateway receive time, Unix s"},
        "health": {"type": ["object", "null"], "description": "filter health flags (null: no filter ran)"},
        "filter": {"type": ["object", "null"], "description": "{name, params} of the filter (null: fused upstream)"},
        "calibration": {"type": ["object", "null"]},
        "source": {"type": ["object", "null"], "description": "{kind, spec, description}"},
        "gateway": {"type": "string"},
        "frame": {"type": "string", "description": "world frame of /imu orientation and /tf: ENU"},
    },
    "required": ["type"],
}


def ros2_encoder(type_name: str, msgdef: str) -> Callable[[dict[str, Any]], bytes]:
    """A CDR encoder for one ROS 2 message type: the one `mcap_ros2.writer.Writer` uses itself
    (that class cannot add JSON or protobuf channels, nor close a chunk on a timer)."""
    from mcap_ros2._dynamic import serialize_dynamic
    return serialize_dynamic(type_name, msgdef)[type_name]


def stamp(t_s: float) -> dict[str, int]:
    """builtin_interfaces/Time from seconds (rounded to the nanosecond)."""
    ns = max(0, round(t_s * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def seconds(stamp_msg: Any) -> float:
    return stamp_msg.sec + stamp_msg.nanosec * 1e-9


def tesla(mag_uT: Vector3) -> tuple[float, float, float]:
    return (mag_uT[0] / UT_PER_T, mag_uT[1] / UT_PER_T, mag_uT[2] / UT_PER_T)


def microtesla(field_T: Vector3) -> tuple[float, float, float]:
    """Back from tesla: the exact value for inputs of up to 15 significant digits (a real sensor's),
    within one unit in the last place otherwise (1e-6 has no exact binary form)."""
    return tuple(_microtesla(v) for v in field_T)  # type: ignore[return-value]


def _microtesla(value_T: float) -> float:
    value = value_T * UT_PER_T
    short = float(f"{value:.15g}")
    return short if short / UT_PER_T == value_T else value


def imu_message(t_s: float, accel: Vector3 | None, gyro: Vector3 | None, q: Quaternion | None) -> dict[str, Any]:
    """A sensor_msgs/msg/Imu as a dict; q is (w, x, y, z), written in ROS order x, y, z, w."""
    return {
        "header": {"stamp": stamp(t_s), "frame_id": FRAME_BOARD},
        "orientation": ({"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0} if q is None
                        else dict(zip("xyzw", to_xyzw(q)))),
        "orientation_covariance": NOT_PROVIDED if q is None else UNKNOWN,
        "angular_velocity": _vector(gyro),
        "angular_velocity_covariance": NOT_PROVIDED if gyro is None else UNKNOWN,
        "linear_acceleration": _vector(accel),
        "linear_acceleration_covariance": NOT_PROVIDED if accel is None else UNKNOWN,
    }


def mag_message(t_s: float, mag_uT: Vector3) -> dict[str, Any]:
    """A sensor_msgs/msg/MagneticField as a dict (tesla)."""
    return {"header": {"stamp": stamp(t_s), "frame_id": FRAME_BOARD},
            "magnetic_field": _vector(tesla(mag_uT)), "magnetic_field_covariance": UNKNOWN}


def _vector(v) -> dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": 0.0} if v is None else {"x": v[0], "y": v[1], "z": v[2]}


def frame_transform_schema():
    """The foxglove.FrameTransform schema as the foxglove-sdk publishes it (protobuf)."""
    from foxglove.messages import FrameTransform
    return FrameTransform.get_schema()


def frame_transform(t_s: float, q: Quaternion):
    """foxglove.FrameTransform world -> board: the board frame's orientation in the world frame."""
    from foxglove.messages import FrameTransform, Quaternion as FgQuaternion, Timestamp, Vector3 as FgVector3
    s = stamp(t_s)
    return FrameTransform(timestamp=Timestamp(s["sec"], s["nanosec"]), parent_frame_id=FRAME_WORLD,
                          child_frame_id=FRAME_BOARD, translation=FgVector3(x=0.0, y=0.0, z=0.0),
                          rotation=FgQuaternion(**dict(zip("xyzw", to_xyzw(q)))))


def info_sample(seq: int, t_s: float, rx: float | None, health: dict | None) -> dict[str, Any]:
    return {"type": "sample", "seq": seq, "t": t_s, "rx": rx, "health": health}


def info_config(filter_info: dict | None, calibration: dict | None, source: dict | None) -> dict[str, Any]:
    return {"type": "config", "filter": filter_info, "calibration": calibration, "source": source,
            "gateway": f"imuscope {__version__}", "frame": "ENU"}


def _json(value: Any) -> bytes:
    return json.dumps(value, separators=(",", ":"), allow_nan=False).encode()


class McapRecorder:
    """Writes samples as MCAP, with CsvRecorder's interface (`write(sample, q)`, `close()`, `path`,
    `rows`). An existing file is never overwritten unless `overwrite` is set.

    `write` may also get the sample's wire message (its seq, rx, health go to /imuscope); without it
    seq is the source's or the row number, rx the time of writing. `bind(pipeline, source)` lets the
    recorder note the filter (health flags, a new config when it changes), calibration and source."""

    def __init__(self, path: str | os.PathLike, overwrite: bool = False, *, live: bool = True,
                 source: dict | None = None, chunk_bytes: int = CHUNK_BYTES,
                 flush_interval_s: float | None = FLUSH_INTERVAL_S) -> None:
        self.path = Path(path)
        try:
            self._file = open(self.path, "wb" if overwrite else "xb")
        except FileExistsError:
            raise RecordingExists(f"{self.path}: already exists; not overwriting a recording "
                                  "(choose another name, or pass --force)") from None
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot create: {exc.strerror}") from None
        self.rows = 0
        self._live = live
        self._chunk_bytes = chunk_bytes
        self._flush_interval_s = flush_interval_s
        self._pending_bytes = 0
        self._last_flush = time.monotonic()
        self._pipeline = None
        self._config_key: tuple | None = None
        self._source = source
        from mcap.writer import CompressionType, Writer  # (here: export and filter start without it)
        self._writer = Writer(self._file, chunk_size=1 << 62, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library=f"imuscope {__version__}; mcap-python")
        self._channels = self._register_channels()
        self._encode_imu = ros2_encoder(IMU_TYPE, IMU_MSGDEF)
        self._encode_mag = ros2_encoder(MAG_TYPE, MAG_MSGDEF)
        self._closed = False
        self._last_log_time, self._last_t_s = 0, 0.0

    def _register_channels(self) -> dict[str, int]:
        w = self._writer
        imu = w.register_schema(IMU_TYPE, SchemaEncoding.ROS2, IMU_MSGDEF.encode())
        mag = w.register_schema(MAG_TYPE, SchemaEncoding.ROS2, MAG_MSGDEF.encode())
        tf_schema = frame_transform_schema()
        tf = w.register_schema(tf_schema.name, tf_schema.encoding, tf_schema.data)
        info = w.register_schema(INFO_SCHEMA_NAME, SchemaEncoding.JSONSchema, _json(INFO_SCHEMA))
        return {TOPIC_IMU: w.register_channel(TOPIC_IMU, MessageEncoding.CDR, imu),
                TOPIC_MAG: w.register_channel(TOPIC_MAG, MessageEncoding.CDR, mag),
                TOPIC_TF: w.register_channel(TOPIC_TF, tf_schema.encoding, tf),
                TOPIC_INFO: w.register_channel(TOPIC_INFO, MessageEncoding.JSON, info)}

    def bind(self, pipeline, source: dict | None = None) -> None:
        """Take health flags, filter and calibration from `pipeline`; `source` is source.describe()."""
        if pipeline is not None:
            self._pipeline = pipeline
        if source is not None:
            self._source = source

    def write(self, sample: ImuSample, q: Quaternion | None, message: dict[str, Any] | None = None) -> None:
        """One sample (raw, as it came) with its orientation (w, x, y, z; None: none)."""
        rx = message.get("rx") if message else (time.time() if self._live else None)
        seq = message["seq"] if message else (sample.seq if sample.seq is not None else self.rows)
        log_time = round((rx if rx is not None else max(sample.t_s, 0.0)) * 1e9)
        self._last_log_time, self._last_t_s = log_time, sample.t_s
        self._note_config(log_time)
        self._add(TOPIC_IMU, log_time, seq,
                  self._encode_imu(imu_message(sample.t_s, sample.accel_mps2, sample.gyro_radps, q)))
        if sample.mag_uT is not None:
            self._add(TOPIC_MAG, log_time, seq, self._encode_mag(mag_message(sample.t_s, sample.mag_uT)))
        if q is not None:
            self._add(TOPIC_TF, log_time, seq, frame_transform(sample.t_s, q).encode())
        health = message.get("health") if message else self._health(sample)
        self._add(TOPIC_INFO, log_time, seq, _json(info_sample(seq, sample.t_s, rx, health)))
        self.rows += 1
        self._maybe_flush()

    def add_marker(self, marker: dict[str, Any]) -> None:
        """One marker (outputs/markers.py) on `/imuscope/markers`, logged at the log time of its sensor
        time (the last sample's, less how far before it the marker is); the channel is added with
        the first one."""
        from .markers import MARKER_SCHEMA, MARKER_SCHEMA_NAME, TOPIC_MARKERS
        if TOPIC_MARKERS not in self._channels:
            schema = self._writer.register_schema(MARKER_SCHEMA_NAME, SchemaEncoding.JSONSchema, _json(MARKER_SCHEMA))
            self._channels[TOPIC_MARKERS] = self._writer.register_channel(TOPIC_MARKERS, MessageEncoding.JSON, schema)
        before_ns = round((self._last_t_s - marker["t_s"]) * 1e9)
        self._add(TOPIC_MARKERS, max(0, self._last_log_time - before_ns), 0, _json(marker))
        self._maybe_flush()

    def _health(self, sample: ImuSample) -> dict | None:
        if self._pipeline is None or sample.quat is not None or not sample.has_raw:
            return None
        return self._pipeline.filter.health_flags()

    def _note_config(self, log_time: int) -> None:
        """A config message at the start and whenever the filter or calibration object changes."""
        p = self._pipeline
        key = (id(p.filter), id(p.calibration), p.source_sends_fused is True) if p is not None else ()
        if key == self._config_key:
            return
        self._config_key = key
        filter_info = calibration = None
        if p is not None:
            from ..calibration.live import wire_summary
            filter_info = None if p.source_sends_fused is True else p.filter.describe()
            calibration = wire_summary(p.calibration)
        self._add(TOPIC_INFO, log_time, 0, _json(info_config(filter_info, calibration, self._source)))

    def _add(self, topic: str, log_time: int, seq: int, data: bytes) -> None:
        self._writer.add_message(self._channels[topic], log_time=log_time, data=data, publish_time=log_time,
                                 sequence=seq & 0xFFFFFFFF)
        self._pending_bytes += len(data) + 40

    def _maybe_flush(self) -> None:
        """Close the chunk (whole samples only) when it is full, or live, once a second."""
        if self._pending_bytes >= self._chunk_bytes or (
                self._flush_interval_s is not None
                and time.monotonic() - self._last_flush >= self._flush_interval_s):
            self._writer.flush()
            self._pending_bytes = 0
            self._last_flush = time.monotonic()

    def close(self) -> None:
        """Writes the last chunk, the index and the summary, and closes the file."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> "McapRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def is_mcap_path(path: str | os.PathLike) -> bool:
    return Path(path).suffix.lower() == ".mcap"


def open_recorder(path: str | os.PathLike, overwrite: bool = False, pipeline=None, source: dict | None = None):
    """A recorder for `path`: MCAP for a `.mcap` name (bound to `pipeline` and `source` if given:
    see McapRecorder.bind), recording CSV v1 otherwise. Raises RecordingError (one line) when the
    file cannot be created."""
    if not is_mcap_path(path):
        return CsvRecorder(path, overwrite)
    recorder = McapRecorder(path, overwrite)
    if pipeline is not None or source is not None:
        recorder.bind(pipeline, source)
    return recorder


from .mcap_reader import McapRows  # noqa: E402,F401 - the reading side, where it was


class McapBlockWriter:
    """Writes whole blocks of recorded rows (k x 14: t, a, g, m, q as `csv_recording.read_blocks`
    gives them) as the same four channels McapRecorder writes: each chunk's Message records laid
    out at once in numpy (`mcap_rows`), compressed in worker threads and written with their indexes
    and the summary by `mcap_chunk_file.ChunkFile`: `gateway export`, `gateway filter`. The
    messages are those foxglove-sdk's writer wrote here before (tests/test_mcap_block_writer.py
    holds it as the oracle): channel ids /imuscope 1, /imu 2, /mag 3, /tf 4 (markers 5), each
    channel's sequence counting from 1, log and publish time the header stamp."""

    def __init__(self, path: str | os.PathLike, source: dict | None = None) -> None:
        from .mcap_chunk_file import ChunkFile

        self.path = Path(path)
        self.rows = 0
        try:
            self._file = open(self.path, "wb")
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot create: {exc.strerror}") from None
        self._out = ChunkFile(self._file, profile="ros2", library=f"imuscope {__version__}; mcap chunks")
        self._source = source
        self._sequences = {cid: 0 for cid in range(1, 6)}
        self._pending: list = []  # tables of rows not yet in a chunk
        self._pending_rows = 0
        self._chunk_rows = FIRST_CHUNK_ROWS
        self._head: list[bytes] = []  # message records for the next chunk, ahead of its rows
        self._head_index: dict[int, list[tuple[int, int]]] = {}  # their (log time, offset in the head)
        self._head_bytes = 0
        self._tail_rows = False  # the markers go after the rows of the last chunk
        self._closed = False

    def _channel(self, cid: int) -> bytes:
        """The Schema and Channel records of a channel, the first time it is used (else b"")."""
        if self._out.declared(cid):
            return b""
        from mcap.records import Channel, Schema
        if cid == 5:
            from .markers import MARKER_SCHEMA, MARKER_SCHEMA_NAME, TOPIC_MARKERS
            topic, name, encoding, data, message_encoding = (TOPIC_MARKERS, MARKER_SCHEMA_NAME,
                                                             SchemaEncoding.JSONSchema, _json(MARKER_SCHEMA),
                                                             MessageEncoding.JSON)
        elif cid == 4:
            tf = frame_transform_schema()
            topic, name, encoding, data, message_encoding = TOPIC_TF, tf.name, tf.encoding, tf.data, tf.encoding
        else:
            topic, name, encoding, data, message_encoding = {
                1: (TOPIC_INFO, INFO_SCHEMA_NAME, SchemaEncoding.JSONSchema, _json(INFO_SCHEMA), MessageEncoding.JSON),
                2: (TOPIC_IMU, IMU_TYPE, SchemaEncoding.ROS2, IMU_MSGDEF.encode(), MessageEncoding.CDR),
                3: (TOPIC_MAG, MAG_TYPE, SchemaEncoding.ROS2, MAG_MSGDEF.encode(), MessageEncoding.CDR)}[cid]
        return self._out.declare(Schema(id=cid, name=name, encoding=encoding, data=data),
                                 Channel(id=cid, topic=topic, message_encoding=message_encoding, schema_id=cid,
                                         metadata={}))

    def _message(self, cid: int, log_time: int, data: bytes) -> None:
        """One message (config, marker) for the next chunk, ahead of its rows."""
        from .mcap_rows import message_record
        declared = self._channel(cid)
        self._sequences[cid] += 1
        record = message_record(cid, self._sequences[cid], log_time, data)
        self._head.append(declared + record)
        self._head_index.setdefault(cid, []).append((log_time, self._head_bytes + len(declared)))
        self._head_bytes += len(declared) + len(record)

    def add_marker(self, marker: dict[str, Any]) -> None:
        """One marker (outputs/markers.py) on `/imuscope/markers`, logged at its sensor time (as the
        rows are); it goes into the last chunk, after the rows written so far."""
        self._flush_rows()
        self._message(5, max(0, round(marker["t_s"] * 1e9)), _json(marker))

    def write_block(self, table) -> None:
        """k rows as up to 4k messages, in row order (each row's /imu, /mag, /tf, /imuscope)."""
        import numpy as np

        from .mcap_encode import stamps_ns

        k = len(table)
        if not k:
            return
        t = table[:, 0]
        if not np.isfinite(t).all():  # (its stamp would be any integer: the readers check, this too)
            row = int(np.flatnonzero(~np.isfinite(t))[0])
            raise RecordingError(f"{self.path.name.removesuffix('.partial')}: row {self.rows + row + 1}: "
                                 f"t = {float(t[row])!r} is no time")
        ns = stamps_ns(t)
        if ns.max() >= MAX_STAMP_NS:  # int32 seconds would wrap round
            name = self.path.name.removesuffix(".partial")
            raise RecordingError(f"{name}: t = {float(t.max())!r} s is beyond what a ROS 2 stamp holds "
                                 f"({MAX_STAMP_NS // 1_000_000_000} s)")
        if not self._out.declared(1):
            self._message(1, int(ns[0]), _json(info_config(None, None, self._source)))
        self._pending.append(table)
        self._pending_rows += k
        self.rows += k
        while self._pending_rows >= self._chunk_rows:
            self._batch(self._chunk_rows)

    def _flush_rows(self) -> None:
        while self._pending_rows:
            self._batch(min(self._pending_rows, self._chunk_rows))

    def _batch(self, rows: int) -> None:
        """The next `rows` rows pending as one chunk, the messages queued ahead of them at its
        start: what each channel's sequences start from and which channels are new is settled
        here, the records are laid out and compressed in a worker thread (`_chunk_of_rows`)."""
        import numpy as np

        table = self._pending[0] if len(self._pending) == 1 else np.concatenate(self._pending)
        take, rest = table[:rows], table[rows:]
        self._pending = [rest] if len(rest) else []
        self._pending_rows = len(rest)
        has_mag = int(np.count_nonzero(~np.isnan(take[:, 7])))
        has_tf = int(np.count_nonzero(~np.isnan(take[:, 10])))
        declared = b"".join(self._channel(cid) for cid, present in ((2, True), (3, has_mag), (4, has_tf))
                            if present)
        sequences = dict(self._sequences)
        for cid, count in ((1, rows), (2, rows), (3, has_mag), (4, has_tf)):
            self._sequences[cid] += count
        head = b"".join(self._head) + declared
        job = functools.partial(_chunk_of_rows, take, self.rows - self._pending_rows - rows, sequences, head,
                                self._head_index)
        self._head, self._head_index, self._head_bytes = [], {}, 0
        self._out.add_chunk_job(job, rows)
        if self._out.written_rows:  # (~CHUNK_BYTES of records a chunk, from those written so far)
            self._chunk_rows = max(64, int(CHUNK_BYTES * self._out.written_rows / self._out.written_bytes) + 1)

    def close(self) -> None:
        """The last rows and markers, the index and the summary; RecordingError on a write error."""
        import numpy as np

        if self._closed:
            return
        self._closed = True
        try:
            self._flush_rows()
            if self._head:
                self._out.add_chunk(b"".join(self._head), {cid: tuple(np.array(v, dtype=np.int64).T)
                                                           for cid, v in self._head_index.items()})
            self._out.finish()
            self._file.close()
        except OSError as exc:
            self.abort()
            raise RecordingError(f"{self.path}: cannot write: {exc.strerror or exc}") from None
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        """Stops writing, the file left unfinished (the caller removes it)."""
        self._closed = True
        self._out.abort()
        self._file.close()

    def __enter__(self) -> "McapBlockWriter":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def _chunk_of_rows(table, first_row: int, sequences: dict[int, int], head: bytes,
                   head_index: dict[int, list[tuple[int, int]]]):
    """A chunk's records (worker thread): `head` (records already made: config, markers, the
    Schema and Channel records of channels new in this chunk), then the rows'; with each
    channel's (log times, offsets) of its messages."""
    import numpy as np

    from .mcap_rows import row_records

    rec = row_records(table, first_row, sequences)
    data, index = rec.cut(0, len(table), len(head))
    for cid, early in head_index.items():  # (config, markers: ahead of the rows)
        times, offsets = index.get(cid, (np.zeros(0, np.int64), np.zeros(0, np.int64)))
        index[cid] = (np.concatenate([[t for t, _ in early], times]).astype(np.int64),
                      np.concatenate([[o for _, o in early], offsets]).astype(np.int64))
    return (b"".join([head, data]) if head else data), dict(sorted(index.items()))
