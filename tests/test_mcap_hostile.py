"""Hostile and damaged MCAP files (issue 24, finding 4): every one is refused or read with one line,
never a traceback, a runaway decompression or a leftover OUT.partial; non-finite values never reach
a CSV. Files are built here byte by byte (the MCAP spec's records) or with the `mcap` writer."""

from __future__ import annotations

import math
import struct
import zlib

import pytest
import zstandard
from mcap.writer import CompressionType, Writer

from gateway.cli.export import run_export
from gateway.cli.filter import run_filter
from gateway.outputs.csv_recording import read_recording
from gateway.outputs.mcap_reader import MAX_CHUNK_MIB, MAGIC, McapReadError, read_imu
from gateway.sources import open_source
from gateway.sources.base import SourceError
from test_mcap_foreign import IMU_DEF, Ros2Writer, T0_NS, imu_msg, write_foreign


def record(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


def string(text: str | bytes) -> bytes:
    data = text.encode() if isinstance(text, str) else text
    return struct.pack("<I", len(data)) + data


def header() -> bytes:
    return record(1, string("ros2") + string("hostile"))


def schema_and_channel(msgdef: bytes = IMU_DEF.encode(), name: str = "sensor_msgs/msg/Imu") -> bytes:
    schema = record(3, struct.pack("<H", 1) + string(name) + string("ros2msg") + string(msgdef))
    channel = record(4, struct.pack("<HH", 1, 1) + string("/imu") + string("cdr") + struct.pack("<I", 0))
    return schema + channel


def chunk(compression: str, compressed: bytes, declared: int, crc: int = 0) -> bytes:
    body = struct.pack("<QQQI", 0, 1, declared, crc) + string(compression) + struct.pack("<Q", len(compressed))
    return record(6, body + compressed)


def mcap(*records: bytes) -> bytes:
    return MAGIC + header() + b"".join(records) + record(2, struct.pack("<QQI", 0, 0, 0)) + MAGIC


def export_fails(tmp_path, data: bytes, *words: str, capsys) -> str:
    src, out = tmp_path / "in.mcap", tmp_path / "out.csv"
    src.write_bytes(data)
    assert run_export([str(src), "-o", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    for word in words:
        assert word in err[0], err[0]
    assert not out.exists() and not (tmp_path / "out.csv.partial").exists()
    with pytest.raises(SourceError) as exc:  # the replay says the same in one line
        open_source(f"replay:{src}")
    assert "\n" not in str(exc.value)
    return err[0]


def zeros_zstd(gib: int) -> bytes:
    c = zstandard.ZstdCompressor(level=1).compressobj()
    block = bytes(64 << 20)
    return b"".join([c.compress(block) for _ in range(gib * 16)] + [c.flush()])


def test_a_small_file_declaring_a_2_gib_chunk_is_refused_at_once(tmp_path, capsys):
    data = mcap(schema_and_channel(), chunk("zstd", zeros_zstd(2), 2 << 30))
    assert len(data) < 100_000
    line = export_fails(tmp_path, data, "declares 2048 MiB uncompressed", f"limit {MAX_CHUNK_MIB} MiB", "byte",
                        capsys=capsys)
    assert "refused" in line


def test_a_chunk_holding_more_than_it_declares_is_not_decompressed_past_it(tmp_path, capsys):
    export_fails(tmp_path, mcap(schema_and_channel(), chunk("zstd", zeros_zstd(1), 1 << 20)),
                 "holds more than the 1048576 bytes it declares", capsys=capsys)


def test_a_chunk_declaring_a_terabyte_is_refused(tmp_path, capsys):
    export_fails(tmp_path, mcap(schema_and_channel(), chunk("zstd", b"\x28\xb5\x2f\xfd" + bytes(60), 1 << 40)),
                 "declares 1048576 MiB uncompressed", capsys=capsys)


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_garbage_compressed_chunks_are_one_line(tmp_path, capsys, compression):
    export_fails(tmp_path, mcap(schema_and_channel(), chunk(compression, b"garbage!" * 50, 4096)),
                 "does not decompress", compression, capsys=capsys)


def test_a_chunk_with_a_wrong_crc_is_said_damaged(tmp_path, capsys):
    inner = b"\x00" * 9  # one opcode-0 record of no length
    export_fails(tmp_path, mcap(schema_and_channel(), chunk("", inner, len(inner), crc=zlib.crc32(inner) ^ 1)),
                 "CRC mismatch", capsys=capsys)


def one_message_file(tmp_path, msgdef: bytes, data: bytes = b"\x00\x01\x00\x00" + bytes(64)) -> bytes:
    path = tmp_path / "w.mcap"
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="hostile")
        sid = w.register_schema("sensor_msgs/msg/Imu", "ros2msg", msgdef)
        cid = w.register_channel("/imu", "cdr", sid)
        w.add_message(cid, log_time=1, data=data, publish_time=1)
        w.finish()
    return path.read_bytes()


@pytest.mark.parametrize("msgdef, what", [
    (b"std_msgs/Header header\nfoo/Bar-Baz! x\n", "schema cannot be read"),  # InvalidResourceName
    (b"std_msgs/Header header\n\xff\xfe not utf-8\n", "schema cannot be read"),  # UnicodeDecodeError
    (b"float64 x\nfloat64 y\n", "does not decode as sensor_msgs/msg/Imu"),  # another shape: AttributeError
])
def test_schemas_that_the_ros2_parser_rejects_are_one_line(tmp_path, capsys, msgdef, what):
    export_fails(tmp_path, one_message_file(tmp_path, msgdef), "/imu", what, capsys=capsys)


@pytest.mark.parametrize("data", [
    b"\x00\x01\x00\x00" + struct.pack("<iII", 1, 0, 0xFFFFFFF0) + bytes(320),  # a frame_id of 4 GiB
    b"\x00\x01\x00\x00" + struct.pack("<iII", 1, 0, 6) + b"board\x00" + bytes(40),  # the doubles cut short
    b"\x00\x01\x00\x00" + bytes(8),  # not even a header
], ids=["frame_id past the end", "cut short", "no header"])
def test_a_standard_imu_message_of_the_wrong_size_is_one_line_not_garbage(tmp_path, capsys, data):
    # the schema is the standard Imu, so the fixed-layout path looks first; it hands these to the
    # generic decoder, whose one line names the topic
    export_fails(tmp_path, one_message_file(tmp_path, IMU_DEF.encode(), data), "/imu",
                 "does not decode as sensor_msgs/msg/Imu", capsys=capsys)


def test_an_existing_partial_is_never_overwritten_without_force(tmp_path, capsys):
    src = tmp_path / "in.mcap"
    write_foreign(src, 20)
    partial = tmp_path / "out.csv.partial"
    partial.write_text("someone's half-written export\n")
    with pytest.raises(SystemExit) as exc:
        run_export([str(src), "-o", str(tmp_path / "out.csv")])
    assert exc.value.code == 2
    assert "out.csv.partial already exists" in capsys.readouterr().err
    assert partial.read_text() == "someone's half-written export\n"
    assert run_export([str(src), "-o", str(tmp_path / "out.csv"), "--force"]) == 0
    assert not partial.exists() and len(list(read_recording(tmp_path / "out.csv"))) == 20


def test_non_finite_and_absurd_values_are_refused_the_same_on_every_path(tmp_path, capsys):
    src = tmp_path / "poison.mcap"
    with open(src, "wb") as f:
        w = Ros2Writer(f)
        schema = w.register_msgdef("sensor_msgs/msg/Imu", IMU_DEF)
        for i in range(50):
            m = imu_msg(i, T0_NS + i * 5_000_000)
            if i == 10:
                m["linear_acceleration"]["x"] = math.nan
            elif i == 20:
                m["angular_velocity"]["y"] = math.inf
            elif i == 30:
                m["linear_acceleration"]["z"] = 1e308
            w.write_message("/imu", schema, m, log_time=T0_NS + i * 5_000_000)
        w.finish()
    out = tmp_path / "out.csv"
    assert run_export([str(src), "-o", str(out)]) == 0
    line = capsys.readouterr().err
    assert "3 messages refused" in line and "47 rows" in line
    rows = list(read_recording(out))  # our own reader takes every row back
    assert len(rows) == 47 and all(math.isfinite(v) for s, _ in rows for v in s.accel_mps2 + s.gyro_radps)
    assert "nan" not in out.read_text() and "inf" not in out.read_text()
    source, _ = open_source(f"replay:{src}")
    assert len(source.load()) == 47 and any("3 messages refused" in n for n in source.notes)
    imu = read_imu(src)
    assert len(imu) == 47 and imu.refused == 3
    q = tmp_path / "q.csv"  # the filter runs over the 47 (the reader's refusal is the only check it needs)
    assert run_filter([str(src), "-o", str(q)]) == 0
    assert "3 messages refused" in capsys.readouterr().err and len(q.read_text().splitlines()) == 1 + 47


def test_a_truncated_header_or_a_record_past_the_end_is_one_line(tmp_path, capsys):
    export_fails(tmp_path, MAGIC + b"\x01\xff\xff", "no sensor_msgs/msg/Imu topic", capsys=capsys)
    with pytest.raises(McapReadError, match="not an MCAP file"):
        (tmp_path / "x.mcap").write_bytes(b"PK\x03\x04 a zip")
        read_imu(tmp_path / "x.mcap")


def top_level(data: bytes):
    """(opcode, whole record bytes) of an MCAP's top-level records (magic and footer left out)."""
    pos = 8
    while pos < len(data) - 8:
        op, length = struct.unpack_from("<BQ", data, pos)
        yield op, data[pos:pos + 9 + length]
        pos += 9 + length


@pytest.mark.parametrize("damage", ["dropped", "pointing elsewhere", "one message many times"])
def test_message_indexes_missing_or_lying_read_the_same_rows_by_walking_the_chunk(tmp_path, damage):
    src = tmp_path / "indexed.mcap"
    write_foreign(src, 600, chunk_size=8192)
    expected = read_imu(src)
    records = []
    for op, rec in top_level(src.read_bytes()):
        if op == 7:  # a message index: (channel u16, byte length u32, (log time u64, offset u64)*)
            if damage == "dropped":
                continue
            body = bytearray(rec[9:])
            if damage == "one message many times":  # 20,000 entries on its first message
                cid, nbytes = struct.unpack_from("<HI", body, 0)
                body = struct.pack("<HI", cid, 16 * 20_000) + bytes(body[6:22]) * 20_000 if nbytes else body
                rec = struct.pack("<BQ", 7, len(body)) + bytes(body)
            else:
                struct.pack_into("<Q", body, 6 + 8, 3)  # its first message said to be at offset 3
                rec = rec[:9] + bytes(body)
        records.append(rec)
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(MAGIC + b"".join(records) + record(2, struct.pack("<QQI", 0, 0, 0)) + MAGIC)
    got = read_imu(damaged)
    assert len(got) == len(expected) == 600
    for a, b in ((got.t_s, expected.t_s), (got.accel_mps2, expected.accel_mps2), (got.gyro_radps, expected.gyro_radps)):
        assert (a == b).all()


def test_a_quick_look_reads_the_first_chunks_only_and_lists_the_topics_from_the_summary(tmp_path):
    src = tmp_path / "long.mcap"
    write_foreign(src, n=4000, topics=("/robot/imu", "/arm/imu"), chunk_size=16 * 1024)
    whole = read_imu(src, "/robot/imu")
    look = read_imu(src, max_rows=50)
    assert look.messages < whole.messages / 10  # (it read the whole file before a chunk could end it)
    assert look.imu_topics == ["/robot/imu", "/arm/imu"] and look.topic == "/robot/imu"
    assert look.notes[0].startswith("IMU topics /robot/imu, /arm/imu: playing /robot/imu")


def test_a_footer_pointing_at_a_huge_summary_is_not_followed(tmp_path, monkeypatch):
    from gateway.outputs.mcap_reader import MAX_RECORD_BYTES, _summary_imu_topics
    import mcap.reader
    monkeypatch.setattr(mcap.reader, "make_reader", lambda f: pytest.fail("the summary was read"))
    src = tmp_path / "far.mcap"
    start = len(MAGIC) + len(header())
    with open(src, "wb") as f:
        f.write(MAGIC + header())
        f.truncate(start + MAX_RECORD_BYTES + 1)  # (sparse) the summary would be 64 MiB long
        f.seek(0, 2)
        f.write(record(2, struct.pack("<QQI", start, 0, 0)) + MAGIC)
    assert _summary_imu_topics(src) is None
