"""A replay under the operator's control (`replay_control`), against a real gateway and a real client:
pause, seek (the orientation at the cursor is a straight run's), speed, step, loop, bad values, viewers."""

from __future__ import annotations

import asyncio
import json

import numpy as np
import pytest
from websockets.asyncio.client import connect

from gateway.serve.access import AccessPolicy
from gateway.filters import make_filter
from gateway.outputs.csv_recording import CsvRecorder, read_recording
from gateway.replay_control import Checkpoints, copy_filter
from gateway.sources.simulator import Simulator
from gateway.sources.replay import ReplaySource, load_replay_arrays
from gateway.sources.simulated import SimulatorSource

from conftest import timeout_s
from gateway_harness import running_gateway, samples_of

RATE_HZ = 100.0


def write_recording(path, seconds: float, rate_hz: float = RATE_HZ, seed: int = 3):
    with CsvRecorder(path) as rec:
        for s in Simulator("motion", rate_hz, seed=seed).samples(seconds):
            rec.write(s, None)
    return path


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    return write_recording(tmp_path_factory.mktemp("replay") / "session.csv", 20.0)


def straight_run(path, filter_name: str) -> tuple[np.ndarray, np.ndarray]:
    """(times, orientations) of a fresh filter fed every row per sample, as the live gateway does."""
    f = make_filter(filter_name)
    times, qs = [], []
    for s, _ in read_recording(path):
        times.append(s.t_s)
        qs.append(f.update(s.t_s, s.gyro_radps, s.accel_mps2, s.mag_uT))
    return np.array(times), np.array(qs)


def gather(into: list, items) -> bool:
    """Appends items; True once `into` holds any (for conditions over what arrived so far)."""
    into.extend(items)
    return bool(into)


def q_of(sample: dict) -> list[float]:
    return [sample["q"][k] for k in "wxyz"]


class Client:
    """A WebSocket client that keeps every message, and waits on conditions over them."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.messages: list[dict] = []

    async def next(self) -> dict:
        message = json.loads(await asyncio.wait_for(self.ws.recv(), timeout_s(10)))
        self.messages.append(message)
        return message

    async def until(self, predicate, timeout: float = 10.0) -> dict:
        async with asyncio.timeout(timeout_s(timeout)):
            while True:
                message = await self.next()
                if predicate(message):
                    return message

    async def control(self, **fields) -> dict:
        """Sends a replay_control and returns its answer (ack or error)."""
        await self.ws.send(json.dumps({"type": "replay_control", **fields}))
        return await self.until(lambda m: m["type"] in ("ack", "error"))

    async def sample_with_seq(self, seq: int) -> dict:
        found = []
        await self.until(lambda m: bool(found.extend(s for s in samples_of(m) if s["seq"] == seq) or found))
        return found[0]


async def open_client(url: str, replay: bool = True) -> tuple[Client, object]:
    """A client past the hello and, for a replay, past its first timeline with the recording loaded."""
    ws = await connect(url)
    client = Client(ws)
    await client.until(lambda m: m["type"] == "hello")
    if replay:
        await client.until(lambda m: m["type"] == "timeline" and m["end_s"] is not None)
    return client, ws


def timeline(state: str):
    return lambda m: m["type"] == "timeline" and m["state"] == state


async def test_pause_stops_the_samples_and_the_timeline_stays(recording):
    async with running_gateway(ReplaySource(str(recording))) as gw:
        client, ws = await open_client(gw.url)
        async with ws:
            await client.until(lambda m: bool(samples_of(m)))
            ack = await client.control(action="pause")
            assert ack["type"] == "ack" and ack["timeline"]["state"] == "paused"
            first = await client.until(timeline("paused"))
            start = len(client.messages)
            second = await client.until(timeline("paused"))  # the once-a-second one while paused
            between = client.messages[start:]
            assert not any(samples_of(m) for m in between)
            assert second["t_s"] == first["t_s"] and first["start_s"] == 0.0 and first["end_s"] > 19.9


@pytest.mark.parametrize("filter_name", ["complementary", "vqf"])
async def test_seek_gives_the_orientation_of_a_straight_run_at_that_time(recording, filter_name):
    times, qs = straight_run(recording, filter_name)
    async with running_gateway(ReplaySource(str(recording)), filter_name=filter_name) as gw:
        client, ws = await open_client(gw.url)
        async with ws:
            await client.control(action="pause")
            for target in (13.37, 4.2, 19.0):  # forward, back, near the end
                ack = await client.control(action="seek", t_s=target)
                assert ack["type"] == "ack", ack
                sample = await client.sample_with_seq(ack["from_seq"])
                k = int(np.searchsorted(times, target, side="right")) - 1
                assert sample["t"] == pytest.approx(times[k], abs=1e-6)
                assert q_of(sample) == pytest.approx(qs[k].tolist(), abs=2e-6)
                async with asyncio.timeout(timeout_s(20)):  # later seeks start from a kept state
                    while not gw.replay_control.checkpoints.done:
                        await asyncio.sleep(0.02)
            assert len(gw.replay_control.checkpoints.kept) >= 3  # every 5 s of 20 s


async def test_the_speed_changes_the_pace(recording):
    async with running_gateway(ReplaySource(str(recording))) as gw:
        client, ws = await open_client(gw.url)
        async with ws:
            paces = {}
            for speed in (0.5, 4.0):
                assert (await client.control(action="speed", speed=speed))["timeline"]["speed"] == speed
                ack_seq = gw.pipeline.next_seq
                got: list[dict] = []
                await client.until(lambda m: gather(got, (s for s in samples_of(m) if s["seq"] >= ack_seq + 5))
                                   and got[-1]["rx"] - got[0]["rx"] >= 1.0)
                paces[speed] = (got[-1]["t"] - got[0]["t"]) / (got[-1]["rx"] - got[0]["rx"])
            assert paces[0.5] == pytest.approx(0.5, rel=0.25)
            assert paces[4.0] == pytest.approx(4.0, rel=0.25)


async def test_step_emits_exactly_one_sample(recording):
    times, _ = straight_run(recording, "complementary")
    async with running_gateway(ReplaySource(str(recording))) as gw:
        client, ws = await open_client(gw.url)
        async with ws:
            await client.control(action="pause")
            await client.until(timeline("paused"))
            last = None
            for _ in range(2):
                ack = await client.control(action="step")
                assert ack["type"] == "ack"
                start = len(client.messages)
                sample = await client.sample_with_seq(ack["from_seq"])
                await client.until(timeline("paused"))
                await client.until(timeline("paused"))  # a second later: still nothing else
                stepped = [s for m in client.messages[start:] for s in samples_of(m)]
                assert stepped == [sample]
                if last is not None:
                    assert sample["t"] == pytest.approx(last["t"] + 1 / RATE_HZ, abs=1e-6)
                    assert sample["seq"] == last["seq"] + 1
                last = sample


async def test_loop_restarts_at_the_end_with_the_filter_from_its_start(tmp_path):
    path = write_recording(tmp_path / "short.csv", 1.0)
    times, qs = straight_run(path, "complementary")
    async with running_gateway(ReplaySource(str(path), speed=10.0)) as gw:
        client, ws = await open_client(gw.url)
        async with ws:
            await client.control(action="pause")
            assert (await client.control(action="loop", loop=True))["timeline"]["loop"] is True
            await client.control(action="seek", t_s=0.5)
            start = len(client.messages)
            await client.control(action="play")
            seen: list[dict] = []
            await client.until(lambda m: gather(seen, samples_of(m))
                               and any(b["t"] < a["t"] for a, b in zip(seen, seen[1:])), timeout=20)
            restart = next(b for a, b in zip(seen, seen[1:]) if b["t"] < a["t"])
            assert restart["t"] == times[0]
            assert q_of(restart) == pytest.approx(qs[0].tolist(), abs=2e-6)
            assert not any(m["type"] == "status" and m["state"] == "ended" for m in client.messages[start:])


async def test_an_ended_replay_says_ended_and_plays_again_from_the_start(tmp_path):
    path = write_recording(tmp_path / "short.csv", 0.5)
    async with running_gateway(ReplaySource(str(path), speed=10.0)) as gw:
        client, ws = await open_client(gw.url)
        async with ws:
            await client.until(lambda m: m["type"] == "status" and m["state"] == "ended")
            ended = await client.until(timeline("ended"))
            assert ended["t_s"] == ended["end_s"]
            ack = await client.control(action="play")
            assert ack["type"] == "ack" and ack["timeline"]["state"] in ("playing", "paused")
            again = await client.sample_with_seq(ack["from_seq"])
            assert again["t"] == 0.0
            after_end = client.messages[client.messages.index(ended):]
            assert any(m["type"] == "status" and m["state"] == "connected" for m in after_end)


@pytest.mark.parametrize("fields, word", [
    ({"action": "rewind"}, "action"), ({}, "action"), ({"action": "seek"}, "t_s"),
    ({"action": "seek", "t_s": "5"}, "t_s"), ({"action": "seek", "t_s": True}, "t_s"),
    ({"action": "seek", "t_s": -1}, "t_s"), ({"action": "seek", "t_s": 1e9}, "t_s"),
    ({"action": "speed", "speed": 0}, "speed"), ({"action": "speed", "speed": 10.5}, "speed"),
    ({"action": "speed", "speed": "fast"}, "speed"), ({"action": "speed", "speed": 0.09}, "speed"),
    ({"action": "loop", "loop": "yes"}, "loop"), ({"action": "loop", "loop": 1}, "loop"),
])
async def test_bad_values_are_refused_with_a_sentence(recording, fields, word):
    async with running_gateway(ReplaySource(str(recording))) as gw:
        client, ws = await open_client(gw.url)
        async with ws:
            reply = await client.control(**fields)
            assert reply["type"] == "error" and reply["error"] == "bad-value"
            assert f'"{word}" must' in reply["detail"]
            assert (await client.control(action="pause"))["type"] == "ack"  # the connection goes on


async def test_a_viewer_may_not_control_the_replay_but_follows_it(recording):
    access = AccessPolicy(share=True)
    async with running_gateway(ReplaySource(str(recording)), access=access) as gw:
        operator, op_ws = await open_client(gw.url + "?token=" + access.operator_token)
        viewer, v_ws = await open_client(gw.url + "?token=" + access.viewer_token)
        async with op_ws, v_ws:
            refused = await viewer.control(action="pause")
            assert refused == {"type": "error", "error": "forbidden", "detail": refused["detail"]}
            await operator.control(action="pause")
            await operator.control(action="seek", t_s=8.0)
            followed = await viewer.until(lambda m: m["type"] == "timeline" and m["state"] == "paused"
                                          and m["t_s"] == 8.0)
            assert followed["end_s"] > 19.9


async def test_a_live_stream_has_no_timeline_to_control():
    async with running_gateway(SimulatorSource("motion", 100.0)) as gw:
        client, ws = await open_client(gw.url, replay=False)
        async with ws:
            reply = await client.control(action="pause")
            assert reply["error"] == "bad-value" and "no replay" in reply["detail"]


async def test_switching_filter_while_paused_recomputes_the_whole_recording(recording):
    times, gyro_qs = straight_run(recording, "gyro")
    async with running_gateway(ReplaySource(str(recording))) as gw:
        client, ws = await open_client(gw.url)
        async with ws:
            await client.control(action="pause")
            ack = await client.control(action="seek", t_s=10.0)
            await client.sample_with_seq(ack["from_seq"])
            await ws.send(json.dumps({"type": "set_filter", "name": "gyro"}))
            await ws.send(json.dumps({"type": "compare", "name": "vqf"}))
            curves = await client.until(lambda m: m["type"] == "replay_curves" and m["filter"] == "gyro"
                                        and m["compare"] == "vqf", timeout=30)
            assert curves["t_s"][0] == 0.0 and curves["t_s"][-1] == times[-1]
            assert len(curves["euler_deg"]["yaw"]) == len(curves["t_s"]) == len(curves["angle_deg"]) <= 1000
            # and the board at the cursor shows the new filter's orientation there
            resynced = await client.until(lambda m: any(s["t"] == 10.0 and "q2" in s for s in samples_of(m)))
            sample = next(s for s in samples_of(resynced) if s["t"] == 10.0)
            k = int(np.searchsorted(times, 10.0, side="right")) - 1
            assert q_of(sample) == pytest.approx(gyro_qs[k].tolist(), abs=2e-6)


@pytest.mark.parametrize("filter_name", ["complementary", "vqf", "gyro"])
def test_kept_states_give_the_same_as_a_run_from_the_start(recording, filter_name):
    arrays = load_replay_arrays(recording, on_reject=pytest.fail)
    checkpoints = Checkpoints(arrays, make_filter(filter_name), None)
    checkpoints.build()
    assert checkpoints.done and len(checkpoints.kept) == 4  # 0, 5, 10, 15 s
    _, qs = straight_run(recording, filter_name)
    f, _ = checkpoints.filters_before(1234)
    q = f.update(float(arrays.t_s[1234]), tuple(arrays.gyro_radps[1234]), tuple(arrays.accel_mps2[1234]),
                 tuple(arrays.mag_uT[1234]))
    assert list(q) == pytest.approx(qs[1234].tolist(), abs=1e-9)


def test_a_fusion_filter_has_no_state_to_copy():
    assert copy_filter(make_filter("fusion")) is None
    assert copy_filter(make_filter("vqf")) is not None


async def test_a_long_seek_does_not_stop_the_stream_for_other_viewers(tmp_path):
    """Before the background pass is done a seek runs the filter over the file from the start;
    it runs off the event loop, so samples keep flowing to every viewer meanwhile."""
    path = write_recording(tmp_path / "long.csv", 240.0, rate_hz=400.0)
    async with running_gateway(ReplaySource(str(path)), filter_name="complementary") as gw:
        operator, operator_ws = await open_client(gw.url)
        watcher, watcher_ws = await open_client(gw.url)
        try:
            await operator_ws.send(json.dumps({"type": "replay_control", "action": "seek", "t_s": 230.0}))
            flowing = []
            ack = None
            async with asyncio.timeout(timeout_s(60)):
                while ack is None:
                    message = await operator.next()
                    if message["type"] in ("ack", "error"):
                        ack = message
                    else:
                        flowing += samples_of(message)
            assert ack["type"] == "ack", ack
            assert len(flowing) > 20  # the stream went on while the seek was computed
            after = await watcher.until(lambda m: any(s["t"] >= 229.9 for s in samples_of(m)))
            assert samples_of(after)
        finally:
            await operator_ws.close()
            await watcher_ws.close()
