"""The real firmware end to end: ELF -> simavr (firmware/sim) -> pty -> gateway -> WebSocket."""

import asyncio
import hashlib
import json
import subprocess

import numpy as np
import pytest
from websockets.asyncio.client import connect

from gateway import quaternion as Q
from gateway.outputs.csv_recording import CsvRecorder, read_recording
from gateway.sources.simulator import simulate
from gateway.sources.firmware_sim import HARNESS, MOTION_RATE_HZ, FirmwareSimSource, build_firmware, motion_rows

from conftest import timeout_s
from gateway_harness import running_gateway, samples_of

pytestmark = pytest.mark.external  # simavr and the AVR toolchain

PTY_BUFFER_FULL_BYTES = 4000  # Linux's pty line discipline holds 4096 bytes in raw mode


@pytest.fixture(scope="module", autouse=True)
def built():
    build_firmware()


async def _run_until(source, sim_seconds, recorder=None, timeout=120):
    """Runs a gateway on the source until its samples' sensor time passes `sim_seconds`."""
    statuses, hellos, samples = [], [], []
    async with running_gateway(source, recorder=recorder) as gw:
        async with connect(gw.url, max_size=2**22) as ws:
            hellos.append(json.loads(await ws.recv()))
            async with asyncio.timeout(timeout_s(timeout)):
                while not samples or samples[-1]["t"] < sim_seconds:
                    m = json.loads(await ws.recv())
                    if m["type"] == "status":
                        statuses.append(m)
                    elif m["type"] in ("hello", "config"):  # config: the format became known
                        hellos.append(m)
                    samples += samples_of(m)
            health = gw.server.health(gw)
    source.close()
    return hellos, statuses, samples, health


async def test_serial_protocol_firmware_streams_30_simulated_seconds_without_gaps_and_follows_the_truth(tmp_path):
    rec = CsvRecorder(tmp_path / "fw.csv")
    source = FirmwareSimSource("motion", ("fast",), seed=1)
    hellos, statuses, samples, health = await _run_until(source, 31.0, recorder=rec)
    rec.close()
    assert hellos[0]["source"]["kind"] == "firmware-sim"
    # the INFO frame, decoded: the chip ids and scales of the modelled sensors
    device = health["link"]["device"]
    assert device["accel"]["addr"] == 0x19 and device["accel"]["lsb_per_g"] == 1000.0
    assert device["gyro"]["addr"] == 0x6B and device["gyro"]["whoami"] == 0xD7
    assert device["gyro"]["lsb_per_dps"] == pytest.approx(1 / 0.00875, rel=1e-6)
    assert device["mag"]["addr"] == 0x1E and device["mag"]["lsb_per_gauss_xy"] == 1100.0
    assert device["mag"]["lsb_per_gauss_z"] == 980.0
    # no sequence gaps over >= 30 s of simulated time, at the firmware's 200 Hz
    rows = [s for s, _ in read_recording(tmp_path / "fw.csv")]
    seqs = [s["seq"] for s in samples]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    assert health["link"]["seq_gaps"] == 0 and health["link"]["crc_errors"] == 0
    t = np.array([r.t_s for r in rows])
    assert t[-1] - t[0] >= 30.0
    assert np.median(np.diff(t)) == pytest.approx(1 / 200, rel=1e-3)
    # the fused orientation follows the simulator's ground truth that drove the sensor models.
    # Bound: 1.5 deg of inclination at worst, 1 deg RMS (measured here: 0.78 max, 0.57 RMS). The
    # sensor model's accelerometer offset alone tilts the estimate by ~0.6 deg; the 0.1 /s gain lags a
    # few tenths of a degree after fast moves; the firmware samples the 400 Hz truth 0-2.5 ms late.
    # Heading is not compared: the default filter is 6D and holds heading with the gyro only.
    truth = simulate("motion", duration_s=float(t[-1]) + 1.0, rate_hz=MOTION_RATE_HZ, seed=1).quat_true
    est = [q for _, q in read_recording(tmp_path / "fw.csv")]
    errors = [Q.inclination_error_deg(tuple(q), tuple(truth[min(len(truth) - 1, int(round(ts * MOTION_RATE_HZ)))]))
              for ts, q in zip(t, est) if ts > 5.0]
    print(f"inclination error vs truth after 5 s: max {max(errors):.2f} deg, "
          f"rms {float(np.sqrt(np.mean(np.square(errors)))):.2f} deg over {len(errors)} samples")
    assert max(errors) < 1.5
    assert float(np.sqrt(np.mean(np.square(errors)))) < 1.0


async def test_a_sensor_that_does_not_answer_is_reported_and_the_others_stream():
    source = FirmwareSimSource("rest", ("fast", "no-gyro"))
    _, statuses, samples, health = await _run_until(source, 3.0)
    assert any("gyro NOT FOUND" in s["detail"] for s in statuses)
    assert health["link"]["device"]["gyro"] is None and health["link"]["device"]["accel"] is not None
    assert all(s["gyro_radps"] is None and s["accel_mps2"] is not None for s in samples[-50:])
    q = samples[-1]["q"]
    assert abs(q["w"] ** 2 + q["x"] ** 2 + q["y"] ** 2 + q["z"] ** 2 - 1) < 1e-5


async def test_the_legacy_w_x_y_z_build_works_end_to_end():
    source = FirmwareSimSource("rest", ("legacy", "fast"))
    hellos, _, samples, health = await _run_until(source, 5.0)
    assert health["link"]["format"] == "thesis_lines" and health["link"]["lines_ok"] > 100
    assert any(h["filter"] is None for h in hellos)  # fused on the board: no filter in the gateway
    assert all(s["accel_mps2"] is None for s in samples)
    q = samples[-1]["q"]
    # the simulator's rest pose is tilted at most 10 deg: the board's own filter says so too
    assert Q.inclination_error_deg((q["w"], q["x"], q["y"], q["z"]), Q.IDENTITY) < 15.0


def test_the_same_input_gives_byte_identical_serial_output(tmp_path):
    motion = tmp_path / "motion.txt"
    with open(motion, "w") as f:
        proc = subprocess.Popen(["head", "-n", "2400"], stdin=subprocess.PIPE, stdout=f, text=True)
        motion_rows("bumps", 3, proc.stdin)
        proc.stdin.close()
        proc.wait()
    digests = []
    for run in range(2):
        out = tmp_path / f"serial{run}.bin"
        subprocess.run([str(HARNESS), "--out", str(out), "--duration-s", "6", "--quiet", str(motion)],
                       check=True, capture_output=True, timeout=timeout_s(120))
        digests.append(hashlib.sha256(out.read_bytes()).hexdigest())
        assert out.stat().st_size > 6 * 200 * 30 * 0.9  # ~200 SAMPLE frames of 30 bytes a second
    assert digests[0] == digests[1]


def test_a_stalled_reader_loses_nothing(tmp_path):
    """The harness's UART bridge holds simulated time while the pty reader does not read."""
    import serial
    import time as _time

    from gateway.decoders.serial_protocol import SerialProtocolDecoder

    link = tmp_path / "tty"
    harness = subprocess.Popen([str(HARNESS), "--pty", "--pty-link", str(link), "--fast", "--quiet", "rest"],
                               stderr=subprocess.PIPE, text=True)
    try:
        deadline = _time.monotonic() + timeout_s(20)
        while not link.exists() and _time.monotonic() < deadline:
            _time.sleep(0.02)
        port = serial.Serial(str(link), 115200, timeout=0.2)
        decoder = SerialProtocolDecoder()
        samples = []

        def read_until(count):
            end = _time.monotonic() + timeout_s(20)
            while len(samples) < count and _time.monotonic() < end:
                samples.extend(decoder.feed(port.read(4096)))

        read_until(200)
        before = len(samples)
        # the reader stalls until the pty is full: from then on the firmware is held (simulated time
        # stops) rather than losing frames
        end = _time.monotonic() + timeout_s(20)
        while port.in_waiting < PTY_BUFFER_FULL_BYTES and _time.monotonic() < end:
            _time.sleep(0.02)
        stalled_with = port.in_waiting
        read_until(before + 400)
        port.close()
    finally:
        harness.terminate()
        harness.wait(timeout_s(10))
    seqs = [s.seq for s in samples]
    assert stalled_with >= PTY_BUFFER_FULL_BYTES, stalled_with
    assert before >= 200 and len(samples) >= before + 400
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))  # nothing lost across the stall
    assert decoder.stats()["frames_lost"] == 0 and decoder.stats()["crc_errors"] == 0
