"""McapBlockWriter (gateway/outputs/mcap_recording.py: chunks laid out by mcap_rows, written by
mcap_chunk_file) against the oracle it replaced: foxglove-sdk's MCAP writer given the same rows'
messages one log call at a time (the block encoders' bytes, which tests/test_mcap_encode.py checks
against mcap-ros2-support's and the sdk's own encoders). Same messages (topic, sequence, log and
publish time, bytes, in order), channels, schemas and statistics; the file valid for the `mcap`
reader with every CRC checked, the seeking reader (chunk and message indexes) and a linear one;
every /imu and /mag message decoded by mcap-ros2-support to the row's values."""

from __future__ import annotations

import math

import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from mcap.data_stream import RecordBuilder
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import MessageIndex
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

from gateway.outputs import mcap_encode
from gateway.outputs.csv_recording import RecordingError
from gateway.outputs.mcap_chunk_file import message_index
from gateway.outputs.mcap_recording import (IMU_MSGDEF, IMU_TYPE, INFO_SCHEMA, INFO_SCHEMA_NAME, MAG_MSGDEF,
                                            MAG_TYPE, TOPIC_IMU, TOPIC_INFO, TOPIC_MAG, TOPIC_TF, UT_PER_T,
                                            McapBlockWriter, _json, frame_transform_schema, info_config)
from gateway.outputs.markers import MARKER_SCHEMA, MARKER_SCHEMA_NAME, TOPIC_MARKERS

SOURCE = {"kind": "recording", "spec": "in.csv", "description": "recording CSV v1"}


def sdk_write(path: Path, blocks: list[np.ndarray], markers: list[dict]) -> None:
    """The writer export used before: foxglove-sdk's, one log call per message in row order."""
    import foxglove
    from foxglove.mcap import MCAPCompression, MCAPWriteOptions
    from mcap.well_known import MessageEncoding, SchemaEncoding

    context = foxglove.Context()
    writer = foxglove.open_mcap(str(path), allow_overwrite=True, context=context,
                                writer_options=MCAPWriteOptions(compression=MCAPCompression.Zstd, profile="ros2",
                                                                chunk_size=1 << 20))

    def channel(topic, name, encoding, data, message_encoding):
        return foxglove.Channel(topic, schema=foxglove.Schema(name=name, encoding=encoding, data=data),
                                message_encoding=message_encoding, context=context).base.log
    tf = frame_transform_schema()
    info = channel(TOPIC_INFO, INFO_SCHEMA_NAME, SchemaEncoding.JSONSchema, _json(INFO_SCHEMA), MessageEncoding.JSON)
    imu = channel(TOPIC_IMU, IMU_TYPE, SchemaEncoding.ROS2, IMU_MSGDEF.encode(), MessageEncoding.CDR)
    mag = channel(TOPIC_MAG, MAG_TYPE, SchemaEncoding.ROS2, MAG_MSGDEF.encode(), MessageEncoding.CDR)
    tf_log = channel(TOPIC_TF, tf.name, tf.encoding, tf.data, tf.encoding)
    rows = 0
    for table in blocks:
        ns = mcap_encode.stamps_ns(table[:, 0])
        if rows == 0:
            info(_json(info_config(None, None, SOURCE)), int(ns[0]), None)
        imus = mcap_encode.imu_cdr(ns, table[:, 1:4], table[:, 4:7], table[:, 10:14])
        has_mag, has_q = ~np.isnan(table[:, 7]), ~np.isnan(table[:, 10])
        mags = iter(mcap_encode.mag_cdr(ns[has_mag], table[has_mag, 7:10] / UT_PER_T))
        tfs = iter(mcap_encode.frame_transforms(ns[has_q], table[has_q, 10:14]))
        infos = mcap_encode.info_samples(np.arange(rows, rows + len(table)), table[:, 0])
        for i, at in enumerate(ns.tolist()):
            imu(imus[i], at, None)
            if has_mag[i]:
                mag(next(mags), at, None)
            if has_q[i]:
                tf_log(next(tfs), at, None)
            info(infos[i], at, None)
        rows += len(table)
    if markers:
        log = channel(TOPIC_MARKERS, MARKER_SCHEMA_NAME, SchemaEncoding.JSONSchema, _json(MARKER_SCHEMA),
                      MessageEncoding.JSON)
        for marker in markers:
            log(_json(marker), max(0, round(marker["t_s"] * 1e9)), None)
    writer.close()


def ours_write(path: Path, blocks: list[np.ndarray], markers: list[dict]) -> None:
    with McapBlockWriter(path, source=SOURCE) as w:
        for table in blocks:
            w.write_block(table)
        for marker in markers:
            w.add_marker(marker)


def contents(path: Path) -> tuple[list, dict, object]:
    """Messages in file order, channels with their schemas, statistics; every CRC checked on the way."""
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        messages = [(c.topic, m.sequence, m.log_time, m.publish_time, m.data)
                    for _, c, m in reader.iter_messages(log_time_order=False)]
    channels = {c.topic: (c.message_encoding, c.metadata, summary.schemas[c.schema_id].name,
                          summary.schemas[c.schema_id].encoding, summary.schemas[c.schema_id].data)
                for c in summary.channels.values()}
    stats = summary.statistics
    by_topic = {summary.channels[cid].topic: n for cid, n in stats.channel_message_counts.items()}
    return messages, channels, (stats.message_count, stats.message_start_time, stats.message_end_time, by_topic)


def linear(path: Path) -> list:
    """Messages as a reader without the summary sees them (file order), chunk CRCs checked."""
    with open(path, "rb") as f:
        return [(c.topic, m.sequence, m.log_time, m.data)
                for _, c, m in NonSeekingReader(f, validate_crcs=True).iter_messages()]


def _data_and_summary_crcs_hold(path: Path) -> bool:
    data = path.read_bytes()
    footer = len(data) - 8 - 29
    opcode, _, summary_start, summary_offsets, summary_crc = struct.unpack_from("<BQQQI", data, footer)
    data_end = summary_start - 13
    op, _, data_crc = struct.unpack_from("<BQI", data, data_end)
    return (opcode, op) == (0x02, 0x0F) and zlib.crc32(data[:data_end]) == data_crc and \
        zlib.crc32(data[summary_start:footer + 25]) == summary_crc and summary_offsets > summary_start


def recording(n: int, seed: int = 1) -> np.ndarray:
    """n rows at 400 Hz from t = 3599.9 s (stamps of every varint length), mag on every other
    row, an orientation on all but a few; some rows fused-only (no accel/gyro), a quaternion with
    zero and -0.0 components."""
    rng = np.random.default_rng(seed)
    table = np.empty((n, 14))
    table[:, 0] = 3599.9 + np.arange(n) / 400.0
    table[:, 1:7] = rng.normal(size=(n, 6))
    table[:, 7:10] = rng.normal(size=(n, 3)) * 40
    table[1::2, 7:10] = np.nan
    q = rng.normal(size=(n, 4))
    table[:, 10:14] = q / np.linalg.norm(q, axis=1)[:, None]
    table[5, 10:14] = (1.0, 0.0, -0.0, 0.0)
    table[7:12, 10:14] = np.nan
    table[20:23, 1:7] = np.nan
    return table


def _blocks(table: np.ndarray, sizes: list[int]) -> list[np.ndarray]:
    cuts = np.cumsum(sizes)[:-1]
    return [b for b in np.split(table, cuts) if len(b)]


MARKERS = [{"name": "start", "t_s": 3600.0, "recording_s": 0.1, "unix_s": 1.7e9},
           {"name": "turn", "t_s": 3605.5, "recording_s": 5.6, "unix_s": 1.7e9 + 5.5}]


@pytest.mark.parametrize("case", ["many chunks", "one row", "no orientation, no mag", "markers"])
def test_the_file_holds_what_the_sdks_writer_wrote(tmp_path, case):
    table = recording(5000)
    blocks, markers = _blocks(table, [1119, 7, 3000, 874]), []
    if case == "one row":
        blocks = [table[:1]]
    elif case == "no orientation, no mag":
        raw = table[:900].copy()
        raw[:, 7:14] = np.nan
        blocks = _blocks(raw, [300, 600])
    elif case == "markers":
        markers = MARKERS
    sdk, ours = tmp_path / "sdk.mcap", tmp_path / "ours.mcap"
    sdk_write(sdk, blocks, markers)
    ours_write(ours, blocks, markers)
    expected, got = contents(sdk), contents(ours)
    assert got[0] == expected[0]
    assert got[1] == {topic: v for topic, v in expected[1].items() if topic in got[2][3]}  # (channels with messages)
    assert got[2] == expected[2]
    assert _data_and_summary_crcs_hold(ours)
    assert linear(ours) == linear(sdk)  # in file order, without the summary
    if case == "many chunks":
        with open(ours, "rb") as f:
            summary = make_reader(f).get_summary()
        assert len(summary.chunk_indexes) >= 3  # (~1 MiB of records a chunk)
        assert all(0.8 < ci.uncompressed_size / 2**20 < 1.3 for ci in summary.chunk_indexes[:-1])


def test_every_message_index_points_at_its_message(tmp_path):
    path = tmp_path / "ours.mcap"
    ours_write(path, _blocks(recording(4000), [2500, 1500]), MARKERS)
    import zstandard
    records = list(StreamReader(open(path, "rb"), emit_chunks=True, validate_crcs=True).records)
    chunk, checked = None, 0
    for record in records:
        if type(record).__name__ == "Chunk":
            chunk = zstandard.ZstdDecompressor().decompress(record.data, max_output_size=record.uncompressed_size)
            assert len(chunk) == record.uncompressed_size and zlib.crc32(chunk) == record.uncompressed_crc
        elif isinstance(record, MessageIndex):
            for log_time, offset in record.records:
                op, _, channel, _, at = struct.unpack_from("<BQHIQ", chunk, offset)
                assert (op, channel, at) == (0x05, record.channel_id, log_time)
                checked += 1
    assert checked == 4000 * 3 + 2000 + 1 + 2 - 5  # imu, info, tf less 5 rows, mag every other, config, markers


def test_message_index_records_are_the_mcap_librarys():
    times, offsets = np.array([0, 5, 2**40], dtype=np.int64), np.array([7, 400, 2**33], dtype=np.int64)
    builder = RecordBuilder()
    MessageIndex(channel_id=3, records=list(zip(times.tolist(), offsets.tolist()))).write(builder)
    assert message_index(3, times, offsets) == builder.end()


def test_every_imu_and_mag_message_decodes_to_the_rows_values(tmp_path):
    table = recording(3000, seed=4)
    path = tmp_path / "ours.mcap"
    ours_write(path, [table], [])
    factory = DecoderFactory()
    imu, mag = [], []
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=[TOPIC_IMU, TOPIC_MAG]):
            m = factory.decoder_for("cdr", schema)(message.data)
            (imu if channel.topic == TOPIC_IMU else mag).append(m)
    assert len(imu) == 3000 and len(mag) == 1500
    for row, m in zip(table, imu):
        assert m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 == pytest.approx(row[0], abs=1e-9)
        if np.isnan(row[1]):
            assert m.linear_acceleration_covariance[0] == -1 and m.angular_velocity_covariance[0] == -1
        else:
            assert (m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z) == tuple(row[1:4])
            assert (m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z) == tuple(row[4:7])
        if np.isnan(row[10]):
            assert m.orientation_covariance[0] == -1
        else:
            assert (m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z) == tuple(row[10:14])
    for row, m in zip(table[::2], mag):
        assert (m.magnetic_field.x, m.magnetic_field.y, m.magnetic_field.z) == tuple(row[7:10] / UT_PER_T)


def test_a_failure_mid_way_leaves_no_finished_file(tmp_path):
    path = tmp_path / "ours.mcap"
    table = recording(3000)
    with pytest.raises(RecordingError, match="beyond what a ROS 2 stamp holds"):
        with McapBlockWriter(path, source=SOURCE) as w:
            w.write_block(table[:2000])
            far = table[2000:].copy()
            far[-1, 0] = 2.0**31 + 1
            w.write_block(far)
    with open(path, "rb") as f, pytest.raises(Exception):  # no summary, no footer: not a finished MCAP
        make_reader(f).get_summary()


@pytest.mark.parametrize("bad", [math.inf, -math.inf, math.nan])
def test_a_time_that_is_no_number_is_refused_not_stamped_with_any_integer(tmp_path, bad):
    table = recording(300)
    table[123, 0] = bad
    with pytest.raises(RecordingError, match=rf"^ours.mcap: row 124: t = {bad!r} is no time$"):
        with McapBlockWriter(tmp_path / "ours.mcap.partial", source=SOURCE) as w:
            w.write_block(table)


def test_a_directory_that_cannot_be_written_is_one_line(tmp_path):
    with pytest.raises(RecordingError, match="cannot create"):
        McapBlockWriter(tmp_path / "missing" / "x.mcap")
