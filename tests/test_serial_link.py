"""Protocol v1 over a real pty into the gateway: SI samples out, counters, unplug and replug via a
stable path, faults that never reach viewers, raw capture and its playback."""

import asyncio
import json
import random
import urllib.request

import pytest
from websockets.asyncio.client import connect

from gateway.decoders import serial_protocol as p
from gateway.outputs.csv_recording import CsvRecorder, read_recording
from gateway.sources.raw_replay import RawReplaySource
from gateway.sources.serial_port import SerialSource
from gateway.units import RAD_PER_DEG, STANDARD_GRAVITY_M_S2 as G

from conftest import ROOT, PtyPort, timeout_s
from gateway_harness import running_gateway, samples_of

GOLDEN = {c["name"]: c for c in json.loads((ROOT / "firmware/protocol/golden_vectors.json").read_text())["cases"]}
INFO_WIRE = bytes.fromhex(GOLDEN["info_default_all_sensors"]["wire_hex"])
(INFO,) = p.FrameDecoder().feed(INFO_WIRE)
BOOT = b"\x00"  # the firmware ends whatever came before its boot INFO with a lone delimiter


def sample_frame(seq: int, t_us: int) -> p.SampleFrame:
    return p.SampleFrame(seq % 65536, t_us % 2**32, accel=(seq % 200 - 100, -50, 1000), gyro=(seq % 50, -3, 7),
                         mag=(100, -200, 300), flags=0)


def expected_accel_z_mps2() -> float:
    return 1000 / INFO.accel.lsb_per_g * G


@pytest.fixture
def pty(tmp_path):
    """A pty reached through a stable symlink, like /dev/serial/by-id (unplug / plug as the board does)."""
    port = PtyPort(tmp_path / "ttyIMU")
    yield port
    port.close()


async def next_samples(ws, count, timeout=10.0, statuses=None):
    got = []
    async with asyncio.timeout(timeout_s(timeout)):
        while len(got) < count:
            m = json.loads(await ws.recv())
            if m["type"] == "status" and statuses is not None:
                statuses.append(m["state"])
            got += samples_of(m)
    return got


async def test_serial_protocol_frames_arrive_as_si_samples_with_counters(pty):
    async with running_gateway(SerialSource(pty.path, 115200)) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            pty.write(b"bootloader noise\xff\x13" + BOOT + INFO_WIRE + b"".join(p.encode(sample_frame(i, 5000 * i)) for i in range(20)))
            got = await next_samples(ws, 20)
        def health():
            with urllib.request.urlopen(gw.http_url + "/healthz", timeout=timeout_s(5)) as r:
                return json.loads(r.read())
        link = (await asyncio.to_thread(health))["link"]  # blocking: off the loop the server runs on
    assert [s["seq"] for s in got] == list(range(20))
    assert [s["t"] for s in got] == pytest.approx([0.005 * i for i in range(20)])
    assert got[0]["accel_mps2"][2] == pytest.approx(expected_accel_z_mps2(), rel=1e-4)
    assert got[5]["gyro_radps"][0] == pytest.approx(5 / INFO.gyro.lsb_per_dps * RAD_PER_DEG, abs=1e-6)
    assert got[0]["mag_uT"][0] == pytest.approx(100 / INFO.mag.lsb_per_gauss_xy * 100, rel=1e-3)
    assert link["format"] == "protocol_v1" and link["frames_ok"] == 21
    assert link["bad_blocks"] == 1 and link["seq_gaps"] == 0  # the boot noise, dropped at the delimiter


async def test_unplug_and_replug_mid_stream_recovers_by_itself(pty):
    async with running_gateway(SerialSource(pty.path, 115200)) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            pty.write(INFO_WIRE + b"".join(p.encode(sample_frame(i, 5000 * i)) for i in range(10)))
            before = await next_samples(ws, 10)
            statuses = []
            pty.unplug()
            async with asyncio.timeout(timeout_s(10)):
                while "lost" not in statuses:  # the reader has seen the port go
                    m = json.loads(await ws.recv())
                    if m["type"] == "status":
                        statuses.append(m["state"])
            pty.plug()  # the board comes back and boots again: INFO, then seq from 0
            # wait for the reader to reopen before the board speaks (pyserial's open flushes input)
            async with asyncio.timeout(timeout_s(10)):
                while "reconnected" not in statuses:
                    m = json.loads(await ws.recv())
                    if m["type"] == "status":
                        statuses.append(m["state"])
            pty.write(INFO_WIRE + b"".join(p.encode(sample_frame(i, 5000 * i)) for i in range(10)))
            after = await next_samples(ws, 10, statuses=statuses)
    assert "lost" in statuses and statuses.index("lost") < statuses.index("reconnected")
    seqs = [s["seq"] for s in before + after]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)  # the widened seq keeps rising


def flip_bits(data: bytes, ber: float, rng: random.Random) -> bytes:
    out = bytearray(data)
    for i in range(len(out)):
        for bit in range(8):
            if rng.random() < ber:
                out[i] ^= 1 << bit
    return bytes(out)


@pytest.mark.slow
async def test_bit_flips_on_the_link_never_reach_viewers(pty):
    rng = random.Random(1)
    frames = {i: sample_frame(i, 2500 * i) for i in range(4000)}
    async with running_gateway(SerialSource(pty.path, 115200)) as gw:
        async with connect(gw.url, max_size=2**22) as ws:
            await ws.recv()
            pty.write(INFO_WIRE)
            for start in range(0, 4000, 200):
                chunk = b"".join(p.encode(frames[i]) for i in range(start, start + 200))
                pty.write(flip_bits(chunk, 1e-3, rng))
                await asyncio.sleep(0.01)
            got = []
            try:
                async with asyncio.timeout(timeout_s(3)):
                    while True:
                        got += samples_of(json.loads(await ws.recv()))
            except TimeoutError:
                pass
    assert len(got) > 4000 * 0.6
    for s in got:
        f = frames[s["seq"]]
        assert s["accel_mps2"][0] == pytest.approx(f.accel[0] / INFO.accel.lsb_per_g * G, abs=1e-3)
        assert s["gyro_radps"][0] == pytest.approx(f.gyro[0] / INFO.gyro.lsb_per_dps * RAD_PER_DEG, abs=1e-4)
        assert s["t"] == pytest.approx(f.t_us / 1e6, abs=1e-6)


async def test_raw_capture_plays_back_the_same_samples(pty, tmp_path):
    capture = tmp_path / "capture.bin"
    live_csv, replay_csv = tmp_path / "live.csv", tmp_path / "replay.csv"
    stream = INFO_WIRE + b"".join(p.encode(sample_frame(i, 5000 * i)) for i in range(200))
    recorder = CsvRecorder(live_csv)
    with open(capture, "xb") as raw:
        async with running_gateway(SerialSource(pty.path, 115200, raw_capture=raw), recorder=recorder) as gw:
            async with connect(gw.url) as ws:
                await ws.recv()
                pty.write(b"noise" + BOOT + stream)
                await next_samples(ws, 200)
    recorder.close()
    assert capture.read_bytes() == b"noise" + BOOT + stream  # exactly as it came
    recorder = CsvRecorder(replay_csv)
    async with running_gateway(RawReplaySource(str(capture), speed=10.0), recorder=recorder) as gw:
        async with asyncio.timeout(timeout_s(10)):
            while gw.source_state != "ended":
                await asyncio.sleep(0.05)
    recorder.close()
    live, replayed = list(read_recording(live_csv)), list(read_recording(replay_csv))
    assert len(live) == len(replayed) == 200
    for (a, qa), (b, qb) in zip(live, replayed):
        assert (a.t_s, a.accel_mps2, a.gyro_radps, a.mag_uT) == (b.t_s, b.accel_mps2, b.gyro_radps, b.mag_uT)
        assert qa == pytest.approx(qb, abs=1e-12)


def test_raw_source_rejects_a_file_that_is_no_capture(tmp_path):
    from gateway.sources import SourceError, open_source
    junk = tmp_path / "junk.bin"
    junk.write_bytes(bytes(range(1, 200)) * 10)
    with pytest.raises(SourceError, match="not a capture"):
        open_source(f"raw:{junk}")


async def test_a_raw_capture_of_sketch_lines_is_re_timed_at_their_rate(tmp_path):
    # MotionCal's Raw: lines carry no time: played back they are stamped 100 a second (before: all
    # at t = 0, so neither paced nor integrated by the filter).
    capture = tmp_path / "sketch.bin"
    capture.write_bytes(b"".join(b"Raw:0,0,8192,0,0,16,200,0,-400\r\n" for _ in range(200)))
    recorder = CsvRecorder(tmp_path / "replay.csv")
    async with running_gateway(RawReplaySource(str(capture), speed=10.0), recorder=recorder) as gw:
        async with asyncio.timeout(timeout_s(10)):
            while gw.source_state != "ended":
                await asyncio.sleep(0.05)
    recorder.close()
    rows = list(read_recording(tmp_path / "replay.csv"))
    assert len(rows) == 200
    times = [s.t_s for s, _ in rows]
    assert times[0] == 0.0 and times[-1] == pytest.approx(199 / 100.0)
    assert all(b - a == pytest.approx(0.01) for a, b in zip(times, times[1:]))
