"""Viewer control over the WebSocket: switch the filter, compare two live, calibrate and save."""

import asyncio
import json

import pytest
from websockets.asyncio.client import connect

from gateway.calibration import store
from gateway.quaternion import angle_between_deg
from gateway.sources.simulated import SimulatorSource

from conftest import timeout_s
from gateway_harness import ask, next_message, running_gateway, samples_of


async def _until(ws, predicate):
    return await next_message(ws, predicate, timeout=15)


async def test_hello_lists_the_filters_and_the_config():
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw:
        async with connect(gw.url) as ws:
            hello = json.loads(await ws.recv())
    names = [f["name"] for f in hello["filters"]]
    assert {"complementary", "gyro", "vqf", "fusion"} <= set(names)
    assert all(isinstance(f["params"], dict) for f in hello["filters"])
    assert hello["filter"]["name"] == "complementary" and hello["compare"] is None and hello["calibration"] is None


async def test_switching_the_filter_live_is_announced_to_every_viewer():
    async with running_gateway(SimulatorSource("motion", 100.0)) as gw:
        async with connect(gw.url) as a, connect(gw.url) as b:
            await a.recv(), await b.recv()
            ack, _ = await ask(a, {"type": "set_filter", "name": "vqf"})
            assert ack["type"] == "ack" and ack["name"] == "vqf"
            config = await _until(b, lambda m: m["type"] == "config")
            assert config["filter"]["name"] == "vqf"
            sample = await _until(b, lambda m: m["type"] == "sample" and m["seq"] >= ack["from_seq"])
            assert sample["health"] is not None and sample["health"]["mode"] in ("6D", "9D")
            for bad in ({"type": "set_filter", "name": "kalman"}, {"type": "set_filter", "name": ["vqf"]},
                        {"type": "set_filter"}, {"type": "compare", "name": 3}):
                reply, _ = await ask(a, bad)
                assert reply["type"] == "error" and reply["error"] == "bad-value"
    assert gw.pipeline.filter.name == "vqf"


@pytest.mark.slow
async def test_compare_runs_a_second_filter_on_the_same_samples():
    async with running_gateway(SimulatorSource("motion", 100.0)) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            ack, _ = await ask(ws, {"type": "compare", "name": "gyro"})
            later = []
            async with asyncio.timeout(timeout_s(15)):
                while len(later) < 300:
                    later += [s for s in samples_of(json.loads(await ws.recv())) if s["seq"] >= ack["from_seq"]]
            for s in later:
                q, q2 = (tuple(m[k] for k in "wxyz") for m in (s["q"], s["q2"]))
                assert s["angle_deg"] == pytest.approx(angle_between_deg(q, q2), abs=0.01)
            assert any(s["angle_deg"] > 1.0 for s in later)  # a different filter: a different answer
            ack, _ = await ask(ws, {"type": "compare", "name": None})
            s = await _until(ws, lambda m: m["type"] == "sample" and m["seq"] > ack["from_seq"])
            assert "q2" not in s


@pytest.mark.slow
async def test_a_gyro_calibration_from_the_dashboard_is_saved_and_applied(tmp_path):
    async with running_gateway(SimulatorSource("rest", 200.0), calibration_dir=tmp_path) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            reply, _ = await ask(ws, {"type": "calibrate", "action": "save"})
            assert reply["type"] == "error" and "nothing to save" in reply["detail"]
            reply, _ = await ask(ws, {"type": "calibrate", "action": "start", "step": "wobble"})
            assert reply["type"] == "error" and "unknown calibration step" in reply["detail"]
            reply, _ = await ask(ws, {"type": "calibrate", "action": "start", "step": "gyro"})
            assert reply["type"] == "ack"
            done = await _until(ws, lambda m: m["type"] == "calibration" and m["state"] == "done")
            assert done["progress"] == 1.0
            reply, before_reply = await ask(ws, {"type": "calibrate", "action": "save"})
            assert reply["type"] == "ack" and reply["path"] == str(tmp_path / "test.json")
            (config,) = [m for m in before_reply if m["type"] == "config"]  # announced to every viewer
            assert config["calibration"]["gyro"] is True and config["calibration"]["mag"] is False
    saved = store.load(tmp_path / "test.json")
    true_offset = SimulatorSource("rest", 200.0).simulator.gyro_offset_radps
    assert saved.gyro_offset_radps == pytest.approx(tuple(true_offset), abs=0.002)
    assert gw.pipeline.calibration is not None  # applied from then on
