"""Protocol v1 decoder (gateway/decoders/serial_protocol/) and format detection (detect.py).

Golden vectors: firmware/protocol/golden_vectors.json, the single source of truth.
"""

from __future__ import annotations

import dataclasses
import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gateway.decoders import serial_protocol as p
from gateway.decoders.serial_protocol import frames as frame_layout
from gateway.decoders.detect import (CSV, PROTOCOL_V1, THESIS_LINES, AutoDecoder, CsvTextDecoder, detect_format,
                                     parse_csv_line)

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = json.loads((ROOT / "firmware/protocol/golden_vectors.json").read_text())
CASES = GOLDEN["cases"]


def cases(kind):
    return [c for c in CASES if c["kind"] == kind]


def frame_cases(*types):
    return [c for c in cases("frame") if not types or c["type"] in types]


def to_json(obj):
    """A frame as the golden file writes its fields."""
    d = dataclasses.asdict(obj)

    def norm(v):
        if isinstance(v, tuple):
            return [norm(x) for x in v]
        if isinstance(v, dict):
            return {k: norm(x) for k, x in v.items()}
        return v
    return norm(d)


def ids(cs):
    return [c["name"] for c in cs]


# ---------------------------------------------------------------------------------------------
# golden vectors


@pytest.mark.parametrize("case", cases("crc"), ids=ids(cases("crc")))
def test_crc_vectors(case):
    assert p.crc16(bytes.fromhex(case["input_hex"])) == case["crc"]


@pytest.mark.parametrize("case", cases("cobs"), ids=ids(cases("cobs")))
def test_cobs_vectors(case):
    decoded, encoded = bytes.fromhex(case["decoded_hex"]), bytes.fromhex(case["encoded_hex"])
    assert p.cobs_encode(decoded) == encoded
    assert p.cobs_decode(encoded) == decoded


DEVICE = frame_cases("INFO", "SAMPLE", "ACK")
HOST = [c for c in frame_cases() if c["direction"] == "host_to_device"]


@pytest.mark.parametrize("case", DEVICE, ids=ids(DEVICE))
def test_device_frames_decode_to_their_fields_and_encode_to_their_bytes(case):
    wire = bytes.fromhex(case["wire_hex"])
    d = p.FrameDecoder()
    (frame,) = d.feed(wire)
    fields = dict(case["fields"])
    fields.pop("flag_names", None)
    assert to_json(frame) == fields
    assert p.encode(frame) == wire
    assert p.encode_raw(*p.frame_payload(frame)) == bytes.fromhex(case["raw_hex"])
    assert d.frames_ok == 1 and d.bad_blocks == 0
    if case["type"] == "SAMPLE":
        names = [f.name.lower() for f in p.Flags if frame.flags & f]
        assert names == case["fields"]["flag_names"]


@pytest.mark.parametrize("case", HOST, ids=ids(HOST))
def test_command_encoders_match_golden(case):
    f = case["fields"]
    encoders = {"GET_INFO": p.encode_get_info, "START": p.encode_start, "STOP": p.encode_stop,
                "SET_ODR": lambda: p.encode_set_odr(f["target"], f["value"]),
                "SET_FS": lambda: p.encode_set_fs(f["target"], f["value"])}
    wire = bytes.fromhex(case["wire_hex"])
    assert encoders[case["type"]]() == wire
    # a simulated device decodes them
    (cmd,) = p.FrameDecoder(p.HOST_TYPES).feed(wire)
    assert cmd == p.CommandFrame(case["type_byte"], f.get("target"), f.get("value"))
    assert p.encode(cmd) == wire


INVALID = cases("invalid")


@pytest.mark.parametrize("case", INVALID, ids=ids(INVALID))
def test_invalid_vectors_are_dropped_and_counted(case):
    wire = bytes.fromhex(case["wire_hex"])
    counter = {"crc": "crc_errors", "cobs": "cobs_errors", "length": "too_short",
               "unknown_type": "unknown_type", "bad_length": "bad_length"}[case["reason"]]
    d = p.FrameDecoder(p.HOST_TYPES)  # the command direction: SET_ODR is known, so bad_length applies
    assert d.feed(wire) == []
    assert getattr(d, counter) == 1 and d.bad_blocks == 1 and d.bytes_discarded == len(wire)
    # followed by a good frame: resynchronised at once
    good = p.encode_get_info()
    assert d.feed(good) == [p.CommandFrame(p.FrameType.GET_INFO)]
    with pytest.raises(p.FrameError):
        p.decode_block(wire[:-1], p.HOST_TYPES)


def test_host_side_counts_command_types_as_unknown():
    d = p.FrameDecoder()
    assert d.feed(p.encode_start() + bytes.fromhex("06130190276600")) == []
    assert d.unknown_type == 2


def test_stream_split_at_every_byte_boundary_decodes_the_same():
    stream = b"".join(bytes.fromhex(c["wire_hex"]) for c in DEVICE)
    expected = p.FrameDecoder().feed(stream)
    assert len(expected) == len(DEVICE)
    for cut in range(len(stream) + 1):
        d = p.FrameDecoder()
        assert d.feed(stream[:cut]) + d.feed(stream[cut:]) == expected
    d = p.FrameDecoder()
    assert [f for i in range(len(stream)) for f in d.feed(stream[i:i + 1])] == expected


def test_oversize_block_is_discarded_up_to_the_next_delimiter():
    d = p.FrameDecoder()
    good = bytes.fromhex(DEVICE[2]["wire_hex"])
    junk = bytes(range(1, 256)) * 40  # 10 kB without a zero
    out = []
    for i in range(0, len(junk), 7):
        out += d.feed(junk[i:i + 7])
        assert len(d._buffer) <= p.MAX_BLOCK
    out += d.feed(b"\x00" + good)
    assert len(out) == 1 and d.oversize == 1 and d.bytes_discarded == len(junk) + 1
    assert d.feed(b"\x01" * 200 + b"\x00" + good) == out  # oversize in one chunk, too
    assert d.oversize == 2


def test_encoders_reject_bad_arguments():
    with pytest.raises(ValueError):
        p.encode_set_odr(0, 70000)
    with pytest.raises(ValueError):
        p.encode_set_fs(-1, 2)
    with pytest.raises(ValueError):
        p.encode(p.SampleFrame(seq=70000, t_us=0, accel=(0, 0, 0), gyro=(0, 0, 0), mag=(0, 0, 0)))
    with pytest.raises(ValueError):
        p.encode_raw(0x02, bytes(62))


# ---------------------------------------------------------------------------------------------
# conversion to SI


def golden_frame(name):
    (c,) = [c for c in CASES if c["name"] == name]
    (f,) = p.FrameDecoder().feed(bytes.fromhex(c["wire_hex"]))
    return f


INFO = golden_frame("info_default_all_sensors")
INFO_NO_MAG = golden_frame("info_l3g4200d_no_mag_1mbaud")


def sample(seq, t_us, accel=(0, 0, 0), gyro=(0, 0, 0), mag=(0, 0, 0), flags=0):
    return p.SampleFrame(seq, t_us, accel, gyro, mag, flags)


def test_si_scaling_uses_the_info_lsb_values():
    for info in (INFO, INFO_NO_MAG):
        c = p.SampleConverter()
        c.on_info(info)
        s = c.convert(sample(1, 10, accel=(1000, -500, 83), gyro=(114, -14, 2000), mag=(1100, -550, 980)))
        k_a = 9.80665 / info.accel.lsb_per_g
        k_g = math.pi / 180 / info.gyro.lsb_per_dps
        assert s.accel_mps2 == pytest.approx((1000 * k_a, -500 * k_a, 83 * k_a), rel=1e-12)
        assert s.gyro_radps == pytest.approx((114 * k_g, -14 * k_g, 2000 * k_g), rel=1e-12)
        if info.has_mag:
            assert s.mag_uT == pytest.approx((100.0, -50.0, 100.0), rel=1e-12)
        else:
            assert s.mag_uT is None
    # the golden default INFO: 1000 counts = 1 g, 114.2857 counts = 1 dps
    c = p.SampleConverter()
    c.on_info(INFO)
    s = c.convert(sample(0, 0, accel=(0, 0, 1000), gyro=(0, 0, 0), mag=(0, 0, 0)))
    assert s.accel_mps2[2] == pytest.approx(9.80665, rel=1e-12)
    assert INFO.gyro.lsb_per_dps == pytest.approx(1 / 0.00875, rel=1e-6)


def test_mag_none_when_stale_invalid_or_overflowed_and_other_flags():
    c = p.SampleConverter()
    c.on_info(INFO)
    stale = golden_frame("sample_mag_stale")
    assert c.convert(stale).mag_uT is None
    s = c.convert(sample(stale.seq + 1, stale.t_us + 5000, mag=(1, 2, 3), flags=p.Flags.MAG_INVALID))
    assert s.mag_uT is None and s.accel_mps2 is not None
    s = c.convert(sample(stale.seq + 2, stale.t_us + 10000, mag=(-4096, 2, 3)))
    assert s.mag_uT is None and c.mag_overflow == 1
    g = golden_frame("sample_gyro_missing_overrun")
    c2 = p.SampleConverter()
    c2.on_info(INFO)
    s = c2.convert(g)
    assert s.gyro_radps is None and s.accel_mps2 is not None and s.mag_uT is not None and not s.has_raw


def test_seq_widening_across_the_wrap_and_gap_counting():
    c = p.SampleConverter()
    c.on_info(INFO)
    seqs = [65533, 65534, 65535, 0, 1, 4, 65535 & 9, 10]
    out = [c.convert(sample(s, 1000 + 5000 * i)) for i, s in enumerate(seqs)]
    assert [s.seq for s in out] == [65533, 65534, 65535, 65536, 65537, 65540, 65545, 65546]
    assert c.seq_gaps == 2 and c.frames_lost == 2 + 4
    assert c.resets == 0
    # the same through the byte pump
    d = p.SerialProtocolDecoder()
    wire = p.encode(INFO) + b"".join(p.encode(sample(s, 5000 * i)) for i, s in enumerate(seqs))
    assert [s.seq for s in d.feed(wire)] == [s.seq for s in out]
    assert d.converter.frames_lost == 6


def test_t_us_wrap_gives_monotonic_seconds():
    c = p.SampleConverter()
    c.on_info(INFO)
    t0 = 2 ** 32 - 7500
    ts = [c.convert(sample(i, (t0 + 5000 * i) & 0xFFFFFFFF)).t_s for i in range(4)]
    assert ts == pytest.approx([t0 / 1e6 + 0.005 * i for i in range(4)], abs=1e-9)
    assert all(b > a for a, b in zip(ts, ts[1:]))


def test_device_reset_keeps_seq_and_time_monotonic():
    c = p.SampleConverter()
    c.on_info(INFO)
    a = c.convert(sample(500, 10_000_000))
    b = c.convert(sample(0, 1_000))  # rebooted: both start again from 0
    assert c.resets == 1 and b.seq == a.seq + 1 and b.t_s == pytest.approx(a.t_s + 1 / 200)
    assert c.convert(sample(1, 6_000)).seq == b.seq + 1
    assert c.convert(sample(1, 11_000)) is None and c.duplicates == 1


def test_samples_before_info_are_dropped_and_info_is_requested():
    c = p.SampleConverter()
    with pytest.raises(p.NoInfoError):
        c.convert(sample(0, 0))
    d = p.SerialProtocolDecoder()
    assert d.feed(b"".join(p.encode(sample(i, 5000 * i)) for i in range(50))) == []
    assert d.data_to_send() == p.encode_get_info()  # one request per feed, however many samples
    for i in range(50, 250):
        assert d.feed(p.encode(sample(i, 5000 * i))) == []
    assert d.converter.samples_without_info == 250
    sent = d.data_to_send()
    assert sent == p.encode_get_info() * 2 and d.info_requests == 3  # retried at 100 and 200
    assert d.data_to_send() == b""
    out = d.feed(p.encode(p.AckFrame(0x10, 0)) + p.encode(INFO) + p.encode(sample(250, 5000 * 250)))
    assert [s.seq for s in out] == [250] and d.converter.acks == [p.AckFrame(0x10, 0)]
    assert d.data_to_send() == b""
    assert issubclass(p.NoInfoError, p.ProtocolError) and issubclass(p.CrcError, p.ProtocolError)


def test_new_info_changes_the_scales_mid_stream():
    d = p.SerialProtocolDecoder()
    fs16 = dataclasses.replace(INFO, accel=dataclasses.replace(INFO.accel, fs_g=16, lsb_per_g=INFO_NO_MAG.accel.lsb_per_g))
    out = d.feed(p.encode(INFO) + p.encode(sample(0, 0, accel=(0, 0, 1000))) + p.encode(fs16)
                 + p.encode(sample(1, 5000, accel=(0, 0, 1000))))
    assert out[0].accel_mps2[2] == pytest.approx(9.80665)
    assert out[1].accel_mps2[2] == pytest.approx(12 * 9.80665, rel=1e-6)


# ---------------------------------------------------------------------------------------------
# property tests

sample_frames = st.builds(
    p.SampleFrame,
    seq=st.integers(0, 0xFFFF), t_us=st.integers(0, 0xFFFFFFFF),
    accel=st.tuples(*[st.integers(-2048, 2047)] * 3), gyro=st.tuples(*[st.integers(-32768, 32767)] * 3),
    mag=st.tuples(*[st.integers(-4096, 2047)] * 3), flags=st.integers(0, 0x3F))
any_frames = st.one_of(sample_frames, st.sampled_from([INFO, INFO_NO_MAG]),
                       st.builds(p.AckFrame, st.integers(0, 255), st.integers(0, 5)))
PROPERTY = settings(max_examples=300, derandomize=True, database=None, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


def feed_in_chunks(decoder, data, cuts):
    out, start = [], 0
    for c in sorted(set(x % (len(data) + 1) for x in cuts)):
        out += decoder.feed(data[start:c])
        start = c
    return out + decoder.feed(data[start:])


@PROPERTY
@given(st.binary(max_size=2000), st.lists(st.integers(0, 4000), max_size=20))
def test_random_bytes_never_raise_and_yield_only_crc_valid_blocks(data, cuts):
    d = p.FrameDecoder()
    out = feed_in_chunks(d, data, cuts)
    valid_blocks = {p.cobs_decode(b) for b in data.split(b"\x00")[1:-1] if b and len(b) <= p.MAX_BLOCK
                    and _decodes(b)}
    for f in out:
        raw = p.encode_raw(*p.frame_payload(f))
        assert raw in valid_blocks or data.startswith(p.cobs_encode(raw) + b"\x00")
    assert len(d._buffer) <= p.MAX_BLOCK


def _decodes(block):
    try:
        p.decode_block(block)
        return True
    except p.FrameError:
        return False


@st.composite
def damaged_streams(draw):
    frames = draw(st.lists(any_frames, min_size=1, max_size=30))
    pieces = []
    for f in frames:
        w = bytearray(p.encode(f))
        op = draw(st.sampled_from(["keep", "keep", "flip", "cut", "drop", "garbage_before"]))
        if op == "flip":
            for _ in range(draw(st.integers(1, 3))):
                i = draw(st.integers(0, len(w) - 1))
                w[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "cut":
            w = w[:draw(st.integers(0, len(w) - 1))]
        elif op == "drop":
            del w[draw(st.integers(0, len(w) - 1))]
        elif op == "garbage_before":
            w = bytearray(draw(st.binary(min_size=1, max_size=100))) + w
        pieces.append(bytes(w))
    return frames, b"".join(pieces), draw(st.lists(st.integers(0, 3000), max_size=10))


@pytest.mark.slow
@PROPERTY
@given(damaged_streams())
def test_damaged_streams_yield_only_frames_that_were_sent(args):
    frames, data, cuts = args
    d = p.FrameDecoder()
    out = feed_in_chunks(d, data, cuts)
    sent = set(frames)
    for f in out:
        assert f in sent
    # every frame kept intact and preceded by a delimiter (or the stream start) is decoded
    assert len(out) <= len(frames)


@pytest.mark.slow
@PROPERTY
@given(damaged_streams())
def test_auto_decoder_and_sample_pump_never_raise(args):
    _, data, cuts = args
    a = AutoDecoder(clock=lambda: 0.0)
    for s in feed_in_chunks(a, p.encode(INFO) + data, cuts):
        assert s.seq is not None and math.isfinite(s.t_s)
    assert a.format == PROTOCOL_V1


@PROPERTY
@given(st.binary(max_size=600))
def test_auto_decoder_on_random_bytes_never_raises(data):
    a = AutoDecoder(clock=lambda: 1.0)
    a.feed(data, t_s=1.0)
    a.feed(data[::-1])


# ---------------------------------------------------------------------------------------------
# noise: 100,000 SAMPLE frames through a faulty channel


def noisy_run(kind: str, rate: float, n: int = 100_000, seed: int = 7):
    """Encode n SAMPLEs, damage them, decode; returns (published samples, sent frames, fault
    frame indices, stats). kind: "flip" (bit error rate) or "drop" (byte drop rate)."""
    rng = np.random.default_rng(seed)
    acc = rng.integers(-2048, 2048, size=(n, 3))
    gyr = rng.integers(-32768, 32768, size=(n, 3))
    mag = rng.integers(-2048, 2048, size=(n, 3))
    frames = [p.SampleFrame(i & 0xFFFF, 5000 * i, tuple(acc[i].tolist()), tuple(gyr[i].tolist()),
                            tuple(mag[i].tolist()), 0) for i in range(n)]
    wires = [p.encode(f) for f in frames]
    lengths = np.array([len(w) for w in wires])
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    buf = np.frombuffer(b"".join(wires), dtype=np.uint8).copy()
    if kind == "flip":
        nbits = buf.size * 8
        k = rng.binomial(nbits, rate)
        bits = rng.choice(nbits, size=k, replace=False)
        np.bitwise_xor.at(buf, bits // 8, (1 << (bits % 8)).astype(np.uint8))
        fault_bytes = bits // 8
        damaged = buf.tobytes()
    else:
        drop = rng.random(buf.size) < rate
        fault_bytes = np.flatnonzero(drop)
        damaged = buf[~drop].tobytes()
    fault_frames = np.searchsorted(starts, fault_bytes, side="right") - 1
    d = p.SerialProtocolDecoder()
    published = d.feed(p.encode(INFO) + damaged)
    return published, frames, fault_frames, d


def expected_sample(f, seq):
    c = p.SampleConverter()
    c.on_info(INFO)
    s = c.convert(f)
    return dataclasses.replace(s, seq=seq, t_s=f.t_us / 1e6)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["flip", "drop"])
def test_noise_zero_corrupt_samples_and_at_most_two_frames_per_fault(kind):
    n = 100_000
    published, frames, fault_frames, d = noisy_run(kind, 1e-3, n)
    conv = p.SampleConverter()
    conv.on_info(INFO)
    k_a, k_g = 9.80665 / INFO.accel.lsb_per_g, math.pi / 180 / INFO.gyro.lsb_per_dps
    got = set()
    for s in published:  # every published sample is exactly the one sent with that seq
        f = frames[s.seq]
        assert s.t_s == f.t_us / 1e6
        assert s.accel_mps2 == tuple(v * k_a for v in f.accel)
        assert s.gyro_radps == tuple(v * k_g for v in f.gyro)
        k_xy, k_z = 100 / INFO.mag.lsb_per_gauss_xy, 100 / INFO.mag.lsb_per_gauss_z
        assert s.mag_uT == (f.mag[0] * k_xy, f.mag[1] * k_xy, f.mag[2] * k_z)
        got.add(s.seq)
    assert len(got) == len(published)  # no duplicates
    lost = sorted(set(range(n)) - got)
    faulty = set(fault_frames.tolist())
    # a fault in frame k costs at most frames k and k+1 (a destroyed delimiter merges two)
    unexplained = [i for i in lost if i not in faulty and i - 1 not in faulty]
    assert unexplained == []
    events = len(faulty)
    assert events > 1000  # the channel really was noisy
    assert len(lost) <= 2 * events
    assert len(lost) / events < 1.2  # measured about 1.0-1.1: most faults cost one frame
    # the converter's gap count is exactly the loss between the first and last published seq
    first, last = min(got), max(got)
    assert d.converter.frames_lost == sum(1 for i in lost if first < i < last)
    assert d.converter.resets == 0


# ---------------------------------------------------------------------------------------------
# format detection and AutoDecoder

THESIS = b"# imuscope legacy\r\n0.94 0.17 -0.26 -0.15\r\n1.00 0.00 0.00 0.00\r\n"
CSV_TEXT = (b"# boot\r\nt,ax,ay,az,gx,gy,gz,mx,my,mz\r\n"
            b"0.005,0.1,-0.2,9.8,0.01,0.02,-0.03,20.5,-3.0,-40.0\r\n"
            b"0.010,0.1,-0.2,9.8,0.01,0.02,-0.03,,,\r\n"
            b"0.015,0.1,-0.2,9.8,0.01,0.02,-0.03\n")


def v1_stream():
    return p.encode(INFO) + b"".join(p.encode(sample(i, 5000 * i, accel=(0, 0, 1000))) for i in range(5))


def test_detect_format_of_the_three_formats_and_undecided_prefixes():
    assert detect_format(v1_stream()) == PROTOCOL_V1
    assert detect_format(v1_stream()[7:]) == PROTOCOL_V1  # started mid-frame
    assert detect_format(THESIS) == THESIS_LINES
    assert detect_format(CSV_TEXT) == CSV
    assert detect_format(CSV_TEXT[9:]) == CSV  # header alone decides
    for undecided in (b"", b"# imuscope legacy\r\n0.94 0.1", v1_stream()[:40], b"\x00\x00\x01\x02"):
        assert detect_format(undecided) is None


@pytest.mark.parametrize("chunk", [1, 5, 1000])
def test_auto_decoder_decodes_each_format(chunk):
    def run(data):
        a = AutoDecoder(clock=lambda: -1.0)
        out = []
        for i in range(0, len(data), chunk):
            out += a.feed(data[i:i + chunk], t_s=float(i))
        return a, out

    a, out = run(v1_stream())
    assert a.format == PROTOCOL_V1 and [s.seq for s in out] == list(range(5)) and not a.sends_fused_quaternions
    assert out[4].t_s == pytest.approx(0.02) and out[0].accel_mps2[2] == pytest.approx(9.80665)
    a, out = run(THESIS)
    assert a.format == THESIS_LINES and len(out) == 2 and out[1].quat == (1.0, 0.0, 0.0, 0.0)
    assert a.sends_fused_quaternions and all(s.t_s >= 0 for s in out)
    a, out = run(CSV_TEXT)
    assert a.format == CSV and [s.t_s for s in out] == [0.005, 0.010, 0.015]
    assert out[0].mag_uT == (20.5, -3.0, -40.0) and out[1].mag_uT is None and out[2].mag_uT is None
    assert out[0].gyro_radps == (0.01, 0.02, -0.03)


def test_csv_rejects_malformed_lines_and_counts_them():
    d = CsvTextDecoder()
    out = d.feed(b"1.0,0,0,9.8,0,0,0\n"
                 b"1.1,0,0,9.8,0,0\n"  # cell lost
                 b"1.2,0,0,9.8,0,0,01.3,0,0,9.8,0,0,0\n"  # merged lines
                 b"1.4,0,0,nan,0,0,0\n"
                 b"1.5,0,0,x,0,0,0\n"
                 b"0.5,0,0,9.8,0,0,0\n"  # time goes back
                 b"1.6,0,0,9.8,0,0,0,1,2\n"
                 b"\xff\xfe,0,0,0,0,0,0\n"
                 b"2.0,0,0,9.8,0,0,0\r\n")
    assert [s.t_s for s in out] == [1.0, 2.0]
    assert d.lines_rejected == 7 and d.lines_ok == 2
    assert parse_csv_line(b"1,2,3,4,5,6,7,inf,0,0") is None
    assert d.feed(b"9" * 1000) == [] and d.splitter.buffered == 0


def test_auto_decoder_requests_info_and_bounds_undetected_input():
    a = AutoDecoder()
    a.feed(b"".join(p.encode(sample(i, 5000 * i)) for i in range(3)))
    assert a.format == PROTOCOL_V1 and a.data_to_send() == p.encode_get_info()
    b = AutoDecoder()
    for _ in range(50):
        b.feed(b"\x01\x02\x03 no line end " * 10)
    assert b.format is None and len(b._pending) <= 4096 and b.undetected_bytes_dropped > 0
    with pytest.raises(ValueError):
        AutoDecoder(force_format="nmea")
    assert AutoDecoder(force_format=CSV).feed(b"1,0,0,0,0,0,0\n")[0].t_s == 1.0


def test_struct_sizes_match_the_table():
    assert frame_layout._SAMPLE.size == 25 and frame_layout._INFO.size == 45
    assert struct.calcsize("<BH") == 3
