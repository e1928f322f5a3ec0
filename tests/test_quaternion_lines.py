"""The thesis firmware's `w x y z` lines: decoder unit tests."""

import math

from gateway.decoders.quaternion_lines import QuaternionLineDecoder, parse_line


def test_lines_decode_normalized_in_any_chunking():
    stream = b"0.94 0.17 -0.26 -0.15\r\n1.00 0.00 0.00 0.00\r\n0.71 0.71 0.00 0.00\r\n"
    whole = QuaternionLineDecoder().feed(stream)
    d = QuaternionLineDecoder()
    bytewise = [q for i in range(len(stream)) for q in d.feed(stream[i:i + 1])]
    assert whole == bytewise and len(whole) == 3
    for q in whole:
        assert math.sqrt(sum(c * c for c in q)) == 1.0 or abs(math.sqrt(sum(c * c for c in q)) - 1) < 1e-12
    w, x, y, z = whole[0]
    n = math.sqrt(0.94 ** 2 + 0.17 ** 2 + 0.26 ** 2 + 0.15 ** 2)
    assert (w, x, y, z) == (0.94 / n, 0.17 / n, -0.26 / n, -0.15 / n)


def test_damaged_lines_are_rejected_and_counted():
    d = QuaternionLineDecoder()
    # a dropped line end merges two lines; a lost digit breaks the norm; garbage; a boot banner
    out = d.feed(b"0.94 0.17 -0.26 -0.150.94 0.17 -0.26 -0.15\r\n"
                 b"0.4 0.17 -0.26 -0.15\r\n\xff\xfe\x00garbage\r\nIMU ready\r\n1.00 0.00 0.00 0.00\r\n")
    assert out == [(1.0, 0.0, 0.0, 0.0)]
    assert d.lines_rejected == 4 and d.lines_ok == 1


def test_endless_garbage_without_newline_does_not_grow_the_buffer():
    d = QuaternionLineDecoder()
    for _ in range(1000):
        d.feed(b"x" * 100)
    assert d.splitter.buffered <= 129  # the line limit (+ its CR)
    assert d.lines_rejected == 1 and d.stats()["lines_too_long"] == 1  # one over-long line, counted once
    assert d.feed(b"\n1 0 0 0\n") == [(1.0, 0.0, 0.0, 0.0)]


def test_non_finite_and_wrong_counts():
    assert parse_line(b"nan 0 0 0") is None
    assert parse_line(b"inf 0 0 0") is None
    assert parse_line(b"1 0 0") is None
    assert parse_line(b"1 0 0 0 0") is None


def test_comment_lines_are_kept_not_counted_as_errors():
    d = QuaternionLineDecoder()
    assert d.feed(b"# gyro not found\r\n1.00 0.00 0.00 0.00\r\n") == [(1.0, 0.0, 0.0, 0.0)]
    assert d.lines_rejected == 0 and d.comments == ["gyro not found"]
