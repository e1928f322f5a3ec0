"""A pty stands in for the USB serial port: thesis-format lines in, the same quaternions out of
the WebSocket; closing the pty (an unplug) gives a `lost` status while the viewer stays connected."""

import asyncio
import json
import os

import pytest
from websockets.asyncio.client import connect

from gateway.decoders.quaternion_lines import parse_line
from gateway.sources import SourceError, open_source
from gateway.sources.serial_port import SerialSource

from conftest import timeout_s
from gateway_harness import running_gateway, samples_of

LINES = [f"{w:.2f} {x:.2f} {y:.2f} {z:.2f}\r\n".encode() for w, x, y, z in [
    (1.0, 0.0, 0.0, 0.0), (0.94, 0.17, -0.26, -0.15), (0.71, 0.71, 0.0, 0.0), (0.5, 0.5, 0.5, 0.5),
    (0.0, 0.0, 0.0, 1.0), (0.71, 0.0, 0.0, -0.71)]]


async def test_quaternion_lines_reach_a_websocket_client_unchanged(pty_port):
    master, path = pty_port
    source = SerialSource(path, 115200)
    async with running_gateway(source) as gw:
        async with connect(gw.url) as ws:
            hello = json.loads(await ws.recv())
            assert hello["source"]["kind"] == "serial"
            os.write(master, b"boot noise\r\n" + b"".join(LINES))
            got, configs = [], []
            async with asyncio.timeout(timeout_s(5)):
                while len(got) < len(LINES):
                    message = json.loads(await ws.recv())
                    if message["type"] == "config":
                        configs.append(message)
                    got += samples_of(message)
    # once the format is known, a config message says no filter runs: the quaternions come fused
    assert len(configs) == 1 and configs[0]["filter"] is None
    expected = [parse_line(line.strip()) for line in LINES]
    for sample, q in zip(got, expected):
        assert [sample["q"][k] for k in "wxyz"] == pytest.approx(q, abs=1e-6)
        assert sample["accel_mps2"] is None and sample["gyro_radps"] is None
    assert [s["seq"] for s in got] == list(range(len(LINES)))


async def test_unplug_reports_lost_and_the_viewer_stays(pty_port):
    master, path = pty_port
    async with running_gateway(SerialSource(path, 115200)) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            os.write(master, LINES[0])
            states = []
            async with asyncio.timeout(timeout_s(5)):
                while not samples_of(json.loads(await ws.recv())):
                    pass
                pty_port.close_master()  # the master side going away is what an unplug looks like
                while "lost" not in states:
                    m = json.loads(await ws.recv())
                    if m["type"] == "status":
                        states.append(m["state"])
            await ws.ping()  # still connected
        assert gw.source_state == "lost"


def test_the_port_is_opened_exclusively(pty_port):
    _, path = pty_port
    first = SerialSource(path, 115200)
    with pytest.raises(SourceError, match="cannot open"):
        SerialSource(path, 115200)
    first._port.close()


def test_spec_parsing_errors_are_one_liners():
    for spec, message in [("serial:", "give a port"), ("serial:/dev/null@fast", "BAUD must be a number"),
                          ("serial:/dev/nonexistent-imuscope@9600", "cannot open"),
                          ("sim@-5", "must be > 0"), ("sim:spin", "unknown scenario"), ("bluetooth:x", "unknown source"),
                          ("replay:/nonexistent.csv", "no such file")]:
        with pytest.raises(SourceError, match=message) as info:
            open_source(spec)
        assert "\n" not in str(info.value)


def test_pyserial_urls_work_too():
    source, _ = open_source("serial:loop://@9600")
    assert source.url == "loop://" and source.baud == 9600


@pytest.mark.parametrize("baud", [0, -1, 2**31, 1.5, True, "9600"])
def test_a_serial_source_refuses_a_baud_pyserial_cannot_set(baud):
    with pytest.raises(SourceError, match="from 1 to 2147483647"):
        SerialSource("loop://", baud)


async def test_events_come_in_the_order_their_bytes_came_even_within_one_read(pty_port):
    """One read holding INFO (no gyro), samples, a second INFO (the gyro joined) and more samples:
    the second INFO's statuses come between the two runs of samples, not after both."""
    from gateway.decoders import serial_protocol as p
    from gateway.sources.base import SourceStatus
    from gateway.sample import ImuSample

    accel, mag = p.AccelInfo(0x19, 0x33, 400, 2, 1000.0), p.MagInfo(0x1E, 0x48, 22000, 1300, 1100.0, 980.0)
    no_gyro = p.InfoFrame(1, (1, 0, 0), True, 200, 115200, accel, p.GyroInfo(), mag)
    with_gyro = p.InfoFrame(1, (1, 0, 0), True, 200, 115200, accel, p.GyroInfo(0x6B, 0xD7, 400, 245, 114.0), mag)
    frames = [no_gyro] + [p.SampleFrame(i, 5000 * i, (0, 0, 1000), (0, 0, 0), (100, 0, 0)) for i in range(3)] + \
             [with_gyro] + [p.SampleFrame(i, 5000 * i, (0, 0, 1000), (0, 0, 0), (100, 0, 0)) for i in range(3, 6)]
    master, path = pty_port
    source = SerialSource(path, 115200)
    os.write(master, b"".join(p.encode(f) for f in frames))  # before the reader starts: its first read has it all
    order = []
    events = source.events()
    try:
        async with asyncio.timeout(timeout_s(5)):
            async for event in events:
                if isinstance(event, ImuSample):
                    order.append("gyro" if event.gyro_radps is not None else "no-gyro")
                elif isinstance(event, SourceStatus) and "found at" in event.detail:
                    order.append("gyro found")
                if order.count("gyro") == 3:
                    break
    finally:
        await events.aclose()
        source.close()
    assert order == ["no-gyro"] * 3 + ["gyro found"] + ["gyro"] * 3
