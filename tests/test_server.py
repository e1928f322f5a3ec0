"""A real websockets client against the real server: hello, samples, health, static files, control."""

import asyncio
import json
import math
import time
import urllib.request

import pytest
from websockets.asyncio.client import connect

from gateway.sources.simulated import SimulatorSource

from conftest import timeout_s
from gateway_harness import collect_samples, running_gateway, wait_until


async def http_get(url: str) -> tuple[int, dict, bytes]:
    def get():
        try:
            with urllib.request.urlopen(url, timeout=timeout_s(5)) as r:
                return r.status, dict(r.headers), r.read()
        except urllib.error.HTTPError as e:
            return e.code, dict(e.headers), e.read()
    return await asyncio.to_thread(get)


@pytest.mark.slow
async def test_hello_first_then_samples_with_seq_rising_by_one_at_the_source_rate():
    async with running_gateway(SimulatorSource("motion", 100.0)) as gw:
        started = time.monotonic()
        hello, samples, _ = await collect_samples(gw.url, 300)
        elapsed = time.monotonic() - started
    assert hello["type"] == "hello" and hello["protocol"] == 1
    assert hello["source"]["kind"] == "sim" and hello["sample_rate_hz"] == 100.0
    assert hello["filter"]["name"] == "complementary" and hello["frame"] == "ENU"
    assert hello["units"]["accel_mps2"] == "m/s^2"
    seqs = [s["seq"] for s in samples]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    for s in samples:
        q = s["q"]
        assert math.sqrt(q["w"] ** 2 + q["x"] ** 2 + q["y"] ** 2 + q["z"] ** 2) == pytest.approx(1, abs=1e-5)
        assert set(s["euler_deg"]) == {"roll", "pitch", "yaw"}
        assert len(s["accel_mps2"]) == 3 and len(s["gyro_radps"]) == 3
        assert s["rx"] == pytest.approx(time.time(), abs=30)
    # sensor time advances 1 / 100 s per sample; wall-clock rate near 100 Hz
    dts = [b["t"] - a["t"] for a, b in zip(samples, samples[1:])]
    assert all(dt == pytest.approx(0.01, abs=1e-6) for dt in dts)
    assert 300 / elapsed == pytest.approx(100, rel=0.25)


@pytest.mark.slow
async def test_high_rates_come_batched_and_complete():
    async with running_gateway(SimulatorSource("motion", 1000.0)) as gw:
        samples, batches = [], 0
        async with connect(gw.url) as ws:
            assert json.loads(await ws.recv())["type"] == "hello"
            async with asyncio.timeout(timeout_s(20)):
                while len(samples) < 2000:
                    m = json.loads(await ws.recv())
                    if m["type"] == "samples":
                        batches += 1
                        samples += m["samples"]
                    elif m["type"] == "sample":
                        samples.append(m)
    seqs = [s["seq"] for s in samples]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    assert batches > 0 and batches < len(samples) / 2  # ~10 per message at 1 kHz


async def test_status_message_when_the_source_ends(tmp_path):
    from gateway.sources.replay import ReplaySource
    path = tmp_path / "short.csv"
    path.write_text("t,ax,ay,az,gx,gy,gz,mx,my,mz\n" +
                    "".join(f"{i / 100},0,0,9.81,0,0,0,,,\n" for i in range(50)))
    async with running_gateway(ReplaySource(str(path), speed=1.0)) as gw:
        _, samples, others = await collect_samples(gw.url, 1)
        async with connect(gw.url) as ws:
            await ws.recv()  # the hello
            async with asyncio.timeout(timeout_s(5)):
                while True:
                    m = json.loads(await ws.recv())
                    if m["type"] == "status":
                        break
    assert m["state"] == "ended" and "short.csv" in m["detail"]


async def test_healthz_and_dashboard_files():
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw:
        await wait_until(lambda: gw.pipeline.samples > 0, what="a first sample")
        status, headers, body = await http_get(gw.http_url + "/healthz")
        health = json.loads(body)
        assert status == 200 and headers["Content-Type"] == "application/json"
        assert health["status"] == "ok" and health["source"]["state"] == "connected"
        assert health["samples"] > 0 and health["filter"] == "complementary"
        status, headers, body = await http_get(gw.http_url + "/")
        assert status == 200 and headers["Content-Type"].startswith("text/html") and b"<html" in body.lower()
        status, headers, _ = await http_get(gw.http_url + "/vendor/three/build/three.module.js")
        assert status == 200 and headers["Content-Type"] == "text/javascript"
        for bad in ("/nope.js", "/../pyproject.toml", "/%2e%2e/pyproject.toml", "/node_modules/three/package.json",
                    "/vendor/three/../../package.json"):
            status, _, _ = await http_get(gw.http_url + bad)
            assert status == 404, bad


@pytest.mark.slow
async def test_control_messages_are_validated_and_answered():
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()  # hello

            async def ask(raw):
                await ws.send(raw)
                async with asyncio.timeout(timeout_s(5)):
                    while True:
                        m = json.loads(await ws.recv())
                        if m["type"] in ("ack", "error"):
                            return m

            assert (await ask("{not json"))["error"] == "bad-json"
            assert (await ask("[1, 2]"))["error"] == "bad-message"
            assert (await ask(b"\x00\x01"))["error"] == "bad-message"
            assert (await ask('{"type": "launch"}'))["error"] == "unknown-type"
            # let the filter learn the gyro bias (2.5 s of samples), so the heading holds still
            await wait_until(lambda: gw.pipeline.samples >= 250, what="2.5 s of samples")
            ack = await ask('{"type": "tare"}')
            assert ack["type"] == "ack" and ack["request"] == "tare"
            async with asyncio.timeout(timeout_s(5)):
                while True:
                    m = json.loads(await ws.recv())
                    if m["type"] == "sample" and m["seq"] >= ack["from_seq"]:
                        break
            assert abs(m["euler_deg"]["yaw"]) < 0.2  # heading zeroed from the acknowledged seq on
            assert (await ask('{"type": "untare"}'))["tare_yaw_deg"] == 0.0


async def test_oversized_client_message_closes_with_1009_and_server_lives_on():
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            await ws.send("x" * 10_000)
            with pytest.raises(Exception):
                async with asyncio.timeout(timeout_s(5)):
                    while True:
                        await ws.recv()
            assert ws.close_code == 1009
        hello, samples, _ = await collect_samples(gw.url, 5)
        assert hello["type"] == "hello" and len(samples) >= 5


def test_the_rate_is_the_sample_rate_by_sensor_time_not_a_burst_of_arrivals():
    from gateway.serve.server import RateMeter
    meter = RateMeter(window_s=2.0)
    for i in range(200):  # 1 s of a 200 Hz device, arriving in 0.5 s (a link catching up)
        meter.tick(10.0 + i * 0.0025, i / 200.0)
    assert abs(meter.rate_hz(10.5) - 200.0) < 1.0
    assert meter.rate_hz(20.0) == 0.0  # nothing in the last 2 s
