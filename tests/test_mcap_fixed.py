"""The MCAP reader's fast path (gateway/outputs/mcap_fixed.py: a chunk's fixed-size CDR records and
our /imuscope times decoded with numpy, chunks decoded in batches) against its oracle: the same
reader with every message through mcap-ros2-support's generic decoder, and mcap's own reader with
json for the /imuscope times. Our files, and foreign ones written by mcap-ros2-support's writer."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mcap.reader import make_reader

from gateway.cli.export import run_export
from gateway.outputs import mcap_reader
from gateway.outputs.csv_recording import CsvRecorder
from gateway.outputs.mcap_fixed import info_times
from gateway.outputs.mcap_reader import read_imu
from gateway.sources.simulator import Simulator
from test_mcap_foreign import RATE_HZ, T0_NS, write_foreign


def _columns(imu) -> np.ndarray:
    return np.column_stack([imu.t_s, imu.accel_mps2, imu.gyro_radps, imu.mag_uT, imu.quat])


def _both(path, monkeypatch, topic=None):
    """read_imu's arrays and notes, fast, then with every message through the generic decoder
    (and how many messages each decoded that way)."""
    calls = []
    real = mcap_reader._generic_decoder

    def counted(ch, width, fail):
        decode = real(ch, width, fail)

        def each(data):
            calls.append(ch.topic)
            return decode(data)
        return each
    monkeypatch.setattr(mcap_reader, "_generic_decoder", counted)
    fast = read_imu(path, topic)
    fast_calls = len(calls)
    monkeypatch.setattr(mcap_reader, "FIXED_LAYOUT", False)
    slow = read_imu(path, topic)
    monkeypatch.setattr(mcap_reader, "FIXED_LAYOUT", True)
    return fast, slow, fast_calls, len(calls) - fast_calls


def _same(fast, slow) -> None:
    a, b = _columns(fast), _columns(slow)
    assert a.shape == b.shape and len(a)
    assert np.array_equal(a.view(np.int64), b.view(np.int64))  # the very bits (NaN, -0.0 too)
    assert fast.notes == slow.notes and fast.topic == slow.topic and fast.refused == slow.refused


@pytest.fixture(scope="module")
def ours(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ours")
    csv = tmp / "r.csv"
    with CsvRecorder(csv) as rec:
        for s in Simulator("motion", 400.0, seed=5).samples(30.0):
            rec.write(s, None)
    assert run_export([str(csv), "-o", str(tmp / "r.mcap")]) == 0
    return tmp / "r.mcap"


def test_our_file_decodes_to_the_same_bits_as_the_generic_decoder(ours, monkeypatch):
    fast, slow, fast_calls, slow_calls = _both(ours, monkeypatch)
    _same(fast, slow)
    assert len(fast) == 12_000 and fast.ours
    assert fast_calls == 0 and slow_calls == 2 * 12_000  # every /imu and /mag message, the other way


def test_our_sensor_times_are_the_json_text_of_every_sample_message(ours):
    with open(ours, "rb") as f:
        expected = [json.loads(m.data)["t"] for _, _, m in make_reader(f).iter_messages(topics=["/imuscope"])
                    if json.loads(m.data)["type"] == "sample"]
    assert len(expected) == 12_000
    assert np.array_equal(read_imu(ours).t_s, np.array(expected))


FOREIGN = {
    "plain": dict(n=1500, chunk_size=4096),
    "two topics, the second": dict(n=1200, topics=("/robot/imu", "/arm/imu"), chunk_size=4096),
    "orientation": dict(n=1200, orientation=True, chunk_size=8192),
    "gyro unknown": dict(n=1200, gyro=False, orientation=True, chunk_size=8192),
    "chunks out of order": dict(n=1200, order=list(range(600, 1200)) + list(range(600)), chunk_size=4096),
    "stamps going back": dict(n=1200, chunk_size=4096, stamps=[T0_NS + i * (10**9 // RATE_HZ)
                                                               - (3 * 10**8 if 500 <= i < 560 else 0) for i in range(1200)]),
    "one big chunk": dict(n=1500),
}


@pytest.mark.parametrize("case", list(FOREIGN))
def test_foreign_files_decode_to_the_same_bits_as_the_generic_decoder(tmp_path, monkeypatch, case):
    monkeypatch.setattr(mcap_reader, "BATCH_BYTES", 20_000)  # several chunks a batch, several batches
    path = tmp_path / "robot.mcap"
    write_foreign(path, **FOREIGN[case])
    topic = "/arm/imu" if "second" in case else None
    fast, slow, fast_calls, slow_calls = _both(path, monkeypatch, topic)
    _same(fast, slow)
    assert fast_calls == 0 and slow_calls > len(fast)  # the Imu and MagneticField messages


def test_a_frame_id_whose_length_varies_still_decodes_without_the_generic_decoder(tmp_path, monkeypatch):
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer as Ros2Writer
    from test_mcap_foreign import IMU_DEF, imu_msg
    path = tmp_path / "frames.mcap"
    with open(path, "wb") as f:
        w = Ros2Writer(f, chunk_size=4096, compression=CompressionType.ZSTD)
        schema = w.register_msgdef("sensor_msgs/msg/Imu", IMU_DEF)
        for i in range(600):
            ns = T0_NS + i * 5_000_000
            w.write_message("/imu", schema, imu_msg(i, ns, frame="x" * (i % 13)), log_time=ns)
        w.finish()
    fast, slow, fast_calls, _ = _both(path, monkeypatch)
    _same(fast, slow)
    assert fast_calls == 0 and len(fast) == 600


def test_info_times_refuse_what_is_not_a_sample_message():
    msgs = [b'{"type":"sample","seq":0,"t":0.0025,"rx":null}', b'{"type":"config","filter":null}',
            b'{"type":"sample","seq":-12,"t":1e-05}', b'{"type":"sample","seq":1,"t":1e}',
            b'{"type":"sample","seq":1,"t":3.25', b'{"type":"sample","seq":,"t":3.25}',
            b'{"type":"sample","seq":7,"t":123456.78901234567}', b'{"type":"sample","seq":8,"t":' + b"1" * 40 + b"}"]
    buf = b"".join(msgs)
    ends = np.cumsum([len(m) for m in msgs])
    got = info_times(buf, ends - [len(m) for m in msgs], ends)
    # a text of number characters that is no number: NaN (the stamp is kept); the rest: not samples
    assert got.tolist()[:2] == [0.0025, 1e-05] and np.isnan(got[2]) and got.tolist()[3:] == [123456.78901234567]
