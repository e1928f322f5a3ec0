"""The sketches' lines over a real pty into the gateway: MotionCal `Raw:` lines at 100 Hz go through the
calibration and the filter like protocol v1 samples; `Orientation:` lines are shown as sent; junk is
counted in the link stats."""

import asyncio
import json
import math
import os
import urllib.request

import pytest
from websockets.asyncio.client import connect

from gateway.calibration.apply import Calibration
from gateway.sources.serial_port import SerialSource

from conftest import timeout_s
from gateway_harness import running_gateway, samples_from, wait_until

RATE_HZ = 100.0
YAW_RATE_DPS = 30.0


def motioncal_raw(i: int) -> bytes:
    """calibration.ino's Raw: line (MotionCal units) for a level board turning about up at YAW_RATE_DPS."""
    gz = int(YAW_RATE_DPS * 16)
    return b"Raw:12,-20,%d,0,0,%d,%d,-32,-402\r\n" % (int(9.81 * 8192 / 9.8), gz, 213 + i % 3)


async def stream(master: int, lines, rate_hz: float) -> None:
    """Writes the lines at the sketch's pace (the board's own rate, not a wait for anything)."""
    for line in lines:
        os.write(master, line)
        await asyncio.sleep(1 / rate_hz)


def healthz(url: str) -> dict:
    with urllib.request.urlopen(url + "/healthz", timeout=timeout_s(5)) as r:
        return json.loads(r.read())


async def samples_until(ws, count: int) -> tuple[list[dict], list[dict]]:
    return await samples_from(ws, count, timeout=20)


@pytest.mark.slow
async def test_motioncal_raw_lines_at_100_hz_are_calibrated_and_fused_by_the_filter(pty_port):
    master, path = pty_port
    junk = [b"Adafruit AHRS - IMU Calibration!\r\n", b"Calibration filesys test\r\n", b"Raw:1,2,3\r\n"]
    lines = junk + [motioncal_raw(i) for i in range(150)]
    async with running_gateway(SerialSource(path, 115200), filter_name="gyro") as gw:
        gw.pipeline.calibration = Calibration(device="test", mag_hard_iron_uT=(10.0, 0.0, 0.0),
                                              gyro_offset_radps=(0.0, 0.0, math.radians(1.0)))
        async with connect(gw.url) as ws:
            hello = json.loads(await ws.recv())
            writer = asyncio.create_task(stream(master, lines, RATE_HZ))
            got, others = await samples_until(ws, 120)
            await writer
            await wait_until(lambda: gw.link_stats().get("lines_ok", 0) == 150, what="every Raw: line decoded")
            link = (await asyncio.to_thread(healthz, gw.http_url))["link"]
    assert hello["filter"] is not None  # a raw stream: the filter runs
    configs = [m for m in others if m["type"] == "config"]
    assert all(c["filter"] is not None for c in configs)
    assert all(s["health"] is not None for s in got)  # the filter's flags: it ran on each sample
    s = got[10]
    assert s["mag_uT"][0] == pytest.approx(21.3 + 0.1 * (10 % 3) - 10.0, abs=1e-9)  # hard iron taken off
    assert s["accel_mps2"][2] == pytest.approx(int(9.81 * 8192 / 9.8) * 9.8 / 8192, abs=1e-4)
    assert s["gyro_radps"][2] == pytest.approx(math.radians(YAW_RATE_DPS - 1.0), abs=1e-6)  # offset taken off
    # the gyro filter integrates the calibrated rate over the lines' arrival times
    yaws = [math.radians(x["euler_deg"]["yaw"]) for x in got]
    turned = sum(math.remainder(b - a, 2 * math.pi) for a, b in zip(yaws, yaws[1:]))
    steps = [b["t"] - a["t"] for a, b in zip(got, got[1:])]
    integrated = sum(dt for dt in steps if 0 < dt <= 0.5)  # (the filters skip a longer gap)
    assert integrated > 0.5 and turned == pytest.approx(math.radians(YAW_RATE_DPS - 1.0) * integrated, rel=0.01)
    assert link["format"] == "sketch_lines" and link["lines_ok"] == 150
    assert link["lines_unknown"] == 2 and link["lines_rejected"] == 1


async def test_orientation_lines_are_shown_as_they_come(pty_port):
    master, path = pty_port
    angles = [(float(h), -12.5, 7.25) for h in range(150, 210)]  # heading pitch roll (Adafruit_AHRS examples)
    lines = [b"Adafruit AHRS Fusion Example\r\n", b"\r\n", b"junk \xff\xfe\r\n"]
    lines += [b"%d - Orientation: %.2f %.2f %.2f\r\n" % (1000 + 10 * i, *a) for i, a in enumerate(angles)]
    async with running_gateway(SerialSource(path, 115200)) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            writer = asyncio.create_task(stream(master, lines, 50.0))
            got, others = await samples_until(ws, len(angles))
            await writer
            link = (await asyncio.to_thread(healthz, gw.http_url))["link"]
    assert [m["filter"] for m in others if m["type"] == "config"] == [None]  # fused on the board: no filter
    assert all(s["health"] is None and s["accel_mps2"] is None for s in got)
    for s, (heading, pitch, roll) in zip(got, angles):
        e = s["euler_deg"]
        assert (e["roll"], e["pitch"]) == (pytest.approx(roll, abs=1e-3), pytest.approx(pitch, abs=1e-3))
        assert math.remainder(e["yaw"] - (heading - 90.0), 360.0) == pytest.approx(0.0, abs=1e-3)
    assert link["format"] == "sketch_lines" and link["lines_ok"] == len(angles)
    assert link["lines_unknown"] == 2 and link["lines_rejected"] == 0


@pytest.mark.slow
def test_the_euler_order_option_reaches_a_serial_source_of_the_gateway_process(pty_port, gateway_process):
    master, path = pty_port
    gw = gateway_process("--source", f"serial:{path}", "--euler-order", "rph")
    os.write(master, b"Adafruit 10 DOF Pitch/Roll/Heading Example\r\n\r\n")

    async def first_samples():
        async with connect(gw.ws_url) as ws:
            await ws.recv()
            writer = asyncio.create_task(stream(master, [b"Orientation: 7.25 -12.50 150.00\r\n"] * 20, 20.0))
            got, _ = await samples_until(ws, 5)
            writer.cancel()
            return got

    got = asyncio.run(first_samples())
    e = got[-1]["euler_deg"]  # roll pitch heading: heading 150 is ENU yaw 240 (-120)
    assert (e["roll"], e["pitch"], e["yaw"]) == (pytest.approx(7.25, abs=1e-3), pytest.approx(-12.5, abs=1e-3),
                                                 pytest.approx(-120.0, abs=1e-3))
    assert "Traceback" not in gw.stop()
