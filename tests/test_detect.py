"""Serial format detection: no format until it proves itself, and a switch when another one does."""

import json
import random

import pytest

from gateway.decoders import protocol_v1 as p
from gateway.decoders.detect import CSV, PROTOCOL_V1, THESIS_LINES, AutoDecoder, detect_format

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
