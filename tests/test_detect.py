"""Serial format detection: no format until it proves itself, and a switch when another one does."""

import json
import math
import random

import pytest

from gateway.decoders import serial_protocol as p
from gateway.decoders.detect import (CSV, PROTOCOL_V1, SKETCH_LINES, THESIS_LINES, AutoDecoder, detect_format,
                                     parse_csv_line)

from conftest import ROOT

GOLDEN = {c["name"]: c for c in json.loads((ROOT / "firmware/protocol/golden_vectors.json").read_text())["cases"]}
INFO_WIRE = bytes.fromhex(GOLDEN["info_default_all_sensors"]["wire_hex"])
BOOT = b"\x00"  # the firmware's lone delimiter before its boot INFO
LINE_NOISE = b"\x8a\x17\nt,\x93\n"  # seen on a real port before the first frame: a "t," line, like a CSV header
CHUNKS = [1, 7, 64, 4096]


def v1_samples(n: int, first_seq: int = 0) -> bytes:
    return b"".join(p.encode(p.SampleFrame(s, 5000 * s, (0, 0, 1000), (1, 2, 3), (10, 20, 30), 0))
                    for s in range(first_seq, first_seq + n))


def v1_boot(n: int) -> bytes:
    """What a board running the imuscope firmware sends after a reset: delimiter, INFO, n SAMPLEs."""
    return BOOT + INFO_WIRE + v1_samples(n)


def csv_lines(n: int, t0: float = 0.0) -> bytes:
    return b"".join(b"%.3f,0.1,-0.2,9.8,0.01,0.02,-0.03\n" % (t0 + 0.005 * i) for i in range(n))


def thesis_lines(n: int) -> bytes:
    return b"1.00 0.00 0.00 0.00\r\n0.94 0.17 -0.26 -0.15\r\n" * (n // 2)


def feed_all(decoder: AutoDecoder, data: bytes, chunk: int) -> list:
    out = []
    for i in range(0, len(data), chunk):
        out += decoder.feed(data[i:i + chunk], t_s=1.0)
    return out


def test_headers_and_comments_do_not_decide_a_sample_line_or_a_frame_does():
    assert detect_format(LINE_NOISE) is None
    assert detect_format(b"# boot\nt,ax,ay,az,gx,gy,gz\n") is None
    assert detect_format(LINE_NOISE + csv_lines(1)) == CSV
    assert detect_format(thesis_lines(2)[:22]) == THESIS_LINES
    assert detect_format(LINE_NOISE + BOOT + INFO_WIRE[:-5]) is None
    assert detect_format(LINE_NOISE + BOOT + INFO_WIRE) == PROTOCOL_V1


def test_a_switch_needs_two_valid_units_in_a_row():
    assert detect_format(csv_lines(1) + b"1,2\n" + csv_lines(1, t0=1.0), units=2) is None
    assert detect_format(csv_lines(2), units=2) == CSV
    assert detect_format(thesis_lines(2), among=(PROTOCOL_V1, CSV), units=2) is None
    assert detect_format(BOOT + INFO_WIRE, units=2) is None and detect_format(v1_boot(1), units=2) == PROTOCOL_V1


@pytest.mark.parametrize("chunk", CHUNKS)
def test_line_noise_before_the_first_frame_does_not_lock_the_stream_to_csv(chunk):
    decoder = AutoDecoder(clock=lambda: 0.0)
    out = feed_all(decoder, LINE_NOISE + v1_boot(200), chunk)
    assert decoder.format == PROTOCOL_V1
    assert [s.seq for s in out] == list(range(200))


@pytest.mark.parametrize("chunk", [1, 7, 64])  # (a chunk with the line and a frame decides protocol v1 at once)
def test_a_stream_misled_by_a_sample_line_in_the_noise_switches_without_losing_a_frame(chunk):
    decoder = AutoDecoder(clock=lambda: 0.0)
    out = feed_all(decoder, b"\x8a\x17\n1.0,0,0,9.8,0,0,0\n" + v1_boot(200), chunk)
    assert decoder.format == PROTOCOL_V1 and decoder.stats()["format_switches"] == 1
    assert [s.seq for s in out if s.seq is not None] == list(range(200))


@pytest.mark.parametrize("chunk", CHUNKS)
@pytest.mark.parametrize("before, after, fmt, expected", [
    (csv_lines(100), v1_boot(100), PROTOCOL_V1, 100),  # the board was reflashed with the imuscope firmware
    (v1_boot(100), thesis_lines(100), THESIS_LINES, 100),  # ... with the thesis firmware
    (v1_boot(100), csv_lines(100, t0=10.0), CSV, 100),
    (thesis_lines(100), csv_lines(100), CSV, 100),
])
def test_the_stream_switches_when_another_format_proves_itself_later(chunk, before, after, fmt, expected):
    decoder = AutoDecoder(clock=lambda: 0.0)
    assert len(feed_all(decoder, before, chunk)) == 100 and decoder.format != fmt
    out = feed_all(decoder, after, chunk)
    assert decoder.format == fmt and decoder.stats()["format_switches"] == 1
    assert len(out) == expected
    assert decoder.sends_fused_quaternions == (fmt == THESIS_LINES)


@pytest.mark.parametrize("chunk", CHUNKS)
def test_the_stream_switches_even_when_the_new_format_starts_mid_chunk(chunk):
    decoder = AutoDecoder(clock=lambda: 0.0)
    out = feed_all(decoder, csv_lines(100) + v1_boot(100), chunk)
    assert decoder.format == PROTOCOL_V1
    assert [s.seq for s in out if s.seq is not None] == list(range(100))


@pytest.mark.parametrize("chunk", CHUNKS)
def test_a_burst_of_noise_in_a_healthy_stream_does_not_switch(chunk):
    rng = random.Random(3)
    noise = bytes(rng.randrange(1, 256) for _ in range(600)) + csv_lines(1, t0=99.0)  # not two in a row
    decoder = AutoDecoder(clock=lambda: 0.0)
    out = feed_all(decoder, v1_boot(50) + BOOT + noise + BOOT + v1_samples(50, first_seq=50), chunk)
    assert decoder.format == PROTOCOL_V1 and decoder.stats()["format_switches"] == 0
    assert [s.seq for s in out] == list(range(100))


def test_a_forced_format_never_switches():
    decoder = AutoDecoder(clock=lambda: 0.0, force_format=CSV)
    decoder.feed(v1_boot(100))
    assert decoder.format == CSV and decoder.stats()["format_switches"] == 0


# ---------------------------------------------------------------------------------------------
# the sketches owners already run (Adafruit_AHRS examples, MotionCal's calibration sketch)

SENSOR_DETAILS = (b"------------------------------------\r\n"
                  b"Sensor:       LSM303\r\n"
                  b"Type:         Acceleration (m/s^2)\r\n"
                  b"Driver Ver:   1\r\n"
                  b"Unique ID:    30301\r\n"
                  b"Min Value:    -156.91 m/s^2\r\n"
                  b"Max Value:    156.91 m/s^2\r\n"
                  b"Resolution:   0.04 m/s^2\r\n"
                  b"------------------------------------\r\n"
                  b"\r\n")


def calibration_ino(loops: int) -> bytes:
    """calibration.ino for MotionCal: its boot chatter, then Raw: (MotionCal units) and Uni: each loop,
    Cal1:/Cal2: now and then."""
    out = [b"Adafruit AHRS - IMU Calibration!\r\n", b"Calibration filesys test\r\n",
           b"Loaded existing calibration\r\n", SENSOR_DETAILS]
    for i in range(loops):
        out.append(b"Raw:%d,-412,8170,%d,-3,7,213,-32,-402\r\n" % (i % 50 - 25, i % 9))
        out.append(b"Uni:%.2f,-0.49,9.77,%.4f,-0.0033,0.0076,21.37,-3.21,-40.18\r\n"
                   % ((i % 50 - 25) * 9.8 / 8192, (i % 9) / 16 * 0.0174533))
        if i % 50 == 49:
            out.append(b"Cal1:0.000,0.000,0.000,0.000,0.000,0.000,-3.350,-0.740,-40.790,45.000\r\n")
            out.append(b"Cal2:0.9650,0.0180,0.0100,0.0180,0.9600,0.0030,0.0100,0.0030,1.0800\r\n")
    return b"".join(out)


def calibrated_orientation_ino(loops: int) -> bytes:
    out = [b"Failed to initialize calibration helper\r\n", SENSOR_DETAILS]
    for i in range(loops):
        out.append(b"Raw: 0.1200, -0.4900, 9.7700, 0.%04d, -0.1875, 0.4375, 21.3700, -3.2100, -40.1800\r\n" % i)
        out.append(b"Orientation: 271.20 -1.35 0.87\r\n")
        out.append(b"Quaternion: 0.7129, 0.0049, -0.0115, 0.7011\r\n")
        out.append(b"Took 4 ms\r\n")
    return b"".join(out)


def ahrs_9dof_ino(loops: int) -> bytes:
    return (b"Adafruit 10 DOF Pitch/Roll/Heading Example\r\n\r\n"
            + b"".join(b"Orientation: 0.87 -1.35 %.2f\r\n" % (i * 0.5) for i in range(loops)))


@pytest.mark.parametrize("capture, fused", [(calibration_ino, False), (calibrated_orientation_ino, True),
                                            (ahrs_9dof_ino, True)])
@pytest.mark.parametrize("chunk", CHUNKS)
def test_the_sketches_lines_are_told_apart_among_their_boot_chatter(capture, fused, chunk):
    data = capture(100)
    assert detect_format(data) == SKETCH_LINES
    decoder = AutoDecoder(clock=lambda: 0.0)
    out = feed_all(decoder, data, chunk)
    assert decoder.format == SKETCH_LINES and decoder.sends_fused_quaternions is fused
    stats = decoder.stats()
    assert stats["lines_rejected"] == 0 and stats["format_switches"] == 0
    assert stats["lines_unknown"] == {calibration_ino: 12, calibrated_orientation_ino: 10, ahrs_9dof_ino: 1}[capture]
    if capture is calibration_ino:  # one sample a reading: the first Raw:, then the Uni: lines
        assert len(out) == 101 and all(s.has_raw and s.quat is None for s in out)
    else:  # one orientation a loop (calibrated_orientation's first loop also gives its Raw: and both kinds)
        assert len(out) == 100 + 2 * (capture is calibrated_orientation_ino)
        assert all(s.quat is not None for s in out[-99:])


def test_sketch_lines_need_their_values_to_decide():
    assert detect_format(b"Adafruit AHRS - IMU Calibration!\r\nRaw:1,2,3\r\nOrientation: 1 2\r\n") is None
    assert detect_format(b"Raw:1,2,3,4,5,6,7,8,9\r\n") == SKETCH_LINES
    assert detect_format(b"Quaternion: 1.0000, 0.0000, 0.0000, 0.0000\r\n") == SKETCH_LINES
    assert detect_format(b"Quaternion: 9, 0, 0, 0\r\n") is None


@pytest.mark.parametrize("chunk", CHUNKS)
@pytest.mark.parametrize("before, after, fmt", [
    (v1_boot(100), calibration_ino(100), SKETCH_LINES),  # reflashed with Adafruit's calibration sketch
    (calibration_ino(100), v1_boot(100), PROTOCOL_V1),  # ... and back to the imuscope firmware
    (thesis_lines(100), ahrs_9dof_ino(100), SKETCH_LINES),
])
def test_a_board_reflashed_to_or_from_a_sketch_switches(chunk, before, after, fmt):
    decoder = AutoDecoder(clock=lambda: 0.0)
    feed_all(decoder, before, chunk)
    assert decoder.format != fmt
    out = feed_all(decoder, after, chunk)
    assert decoder.format == fmt and decoder.stats()["format_switches"] == 1
    assert len(out) >= 98


def test_the_euler_order_reaches_the_sketch_decoder_and_an_unknown_one_is_refused():
    decoder = AutoDecoder(clock=lambda: 0.0, euler_order="rph")
    (s,) = decoder.feed(b"Orientation: 0.00 0.00 0.00\r\n")
    assert s.quat == pytest.approx((math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)))  # heading 0: north, ENU yaw 90
    decoder.set_euler_order("hpr")
    (s,) = decoder.feed(b"Orientation: 180.00 0.00 0.00\r\n")
    assert s.quat == pytest.approx((math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)))
    with pytest.raises(ValueError):
        AutoDecoder(euler_order="ypr")


def test_a_csv_line_needs_accel_and_gyro_and_a_whole_mag_group():
    # the cells are csv_row's (shared with recordings): an empty group is no reading, but a serial
    # CSV sample without accelerometer or gyro is no sample
    s = parse_csv_line(b"0.5,0,0,9.8,0.1,0,0,,,\r\n")
    assert s is not None and s.t_s == 0.5 and s.gyro_radps == (0.1, 0.0, 0.0) and s.mag_uT is None
    assert parse_csv_line(b"0.5,0,0,9.8,0.1,0,0,20,0,-40").mag_uT == (20.0, 0.0, -40.0)
    for bad in (b"0.5,,,,0,0,0", b"0.5,0,0,9.8,,,", b"0.5,0,0,9.8,0,0,0,20,,-40", b",0,0,9.8,0,0,0"):
        assert parse_csv_line(bad) is None, bad
