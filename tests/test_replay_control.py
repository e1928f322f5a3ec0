"""A replay under the operator's control (`replay_control`), against a real gateway and a real client:
pause, seek (the orientation at the cursor is a straight run's), speed, step, loop, bad values, viewers."""

from __future__ import annotations

import asyncio
import json
import threading
import tracemalloc

import numpy as np
import pytest
from websockets.asyncio.client import connect

from gateway.serve.access import AccessPolicy
from gateway.filters import FILTERS, make_filter
from gateway.outputs.csv_recording import CsvRecorder, read_recording
from gateway import replay_control
from gateway.replay_control import CHECKPOINT_EVERY_ROWS, Checkpoints
from gateway.sample import ImuSample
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


def row_from(times: np.ndarray, t_s: float) -> int:
    """The row a seek to t_s goes to: the first at or after it (the last if t_s is after it)."""
    return min(int(np.searchsorted(times, t_s, side="left")), len(times) - 1)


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


@pytest.mark.slow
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
            for target in (13.375, 4.2, 19.0):  # forward (between two rows), back, near the end
                ack = await client.control(action="seek", t_s=target)
                assert ack["type"] == "ack", ack
                sample = await client.sample_with_seq(ack["from_seq"])
                k = row_from(times, target)
                assert sample["t"] == pytest.approx(times[k], abs=1e-6)
                assert ack["timeline"]["t_s"] == pytest.approx(times[k], abs=1e-6)  # the cursor reads it
                assert q_of(sample) == pytest.approx(qs[k].tolist(), abs=2e-6)
                async with asyncio.timeout(timeout_s(20)):  # later seeks start from a kept state
                    while not gw.feature("replay_control").checkpoints.done:
                        await asyncio.sleep(0.02)
            assert len(gw.feature("replay_control").checkpoints.kept) == 2000 // CHECKPOINT_EVERY_ROWS  # of 2000 rows


async def test_a_seek_sends_the_window_before_it_as_a_straight_run_gives_it(recording):
    """After a seek every viewer gets a `history`: the recording's last 10 s before the new position
    (at most 500 samples, the last one the row before it), with a straight run's orientations and the
    rows' vectors; it comes before the sample at the cursor, and a late joiner gets the same."""
    times, qs = straight_run(recording, "vqf")
    rows = [s for s, _ in read_recording(recording)]
    async with running_gateway(ReplaySource(str(recording)), filter_name="vqf") as gw:
        client, ws = await open_client(gw.url)
        async with ws:
            await client.control(action="pause")
            for target, first_t in ((13.375, 3.38), (4.2, 0.0)):  # forward (a full window), back (the start)
                await client.ws.send(json.dumps({"type": "replay_control", "action": "seek", "t_s": target}))
                history = await client.until(lambda m: m["type"] == "history")
                ack = await client.until(lambda m: m["type"] == "ack")
                before = client.messages[:client.messages.index(history)]
                assert not any(s["seq"] == ack["from_seq"] for m in before for s in samples_of(m))
                got = history["samples"]
                k = row_from(times, target)
                assert 0 < len(got) <= 500
                assert got[-1]["t"] == pytest.approx(times[k - 1], abs=1e-6)  # the row before the cursor
                assert got[0]["t"] == pytest.approx(first_t, abs=0.03)
                assert [s["seq"] for s in got] == list(range(ack["from_seq"] - len(got), ack["from_seq"]))
                for s in got:
                    i = int(np.searchsorted(times, s["t"] - 1e-7))
                    assert q_of(s) == pytest.approx(qs[i].tolist(), abs=2e-6)
                    assert s["accel_mps2"] == pytest.approx(list(rows[i].accel_mps2), abs=1e-4)
                    assert s["gyro_radps"] == pytest.approx(list(rows[i].gyro_radps), abs=1e-6)
                at_cursor = await client.sample_with_seq(ack["from_seq"])
                assert at_cursor["t"] == pytest.approx(times[k], abs=1e-6)
            late, late_ws = await open_client(gw.url, replay=False)
            async with late_ws:
                joined = await late.until(lambda m: m["type"] == "history")
            assert [s["t"] for s in joined["samples"]][:len(got)] == [s["t"] for s in got]


async def test_a_late_joiner_gets_the_whole_recordings_curves_of_every_quantity(recording):
    """The curves go out once, when the pass ends; a viewer that joins later gets them (and where the
    replay is) right after its hello and history: the orientations, and the rows' vectors."""
    rows = {round(s.t_s, 4): s for s, _ in read_recording(recording)}
    async with running_gateway(ReplaySource(str(recording))) as gw:
        first, first_ws = await open_client(gw.url)
        async with first_ws:
            await first.until(lambda m: m["type"] == "replay_curves", timeout=20)
        late, late_ws = await open_client(gw.url, replay=False)
        async with late_ws:
            history = await late.until(lambda m: m["type"] == "history")
            curves = await late.until(lambda m: m["type"] == "replay_curves", timeout=5)
        assert late.messages.index(history) == 1  # hello, history, then (samples may come between) these
        assert any(m["type"] == "timeline" and m["end_s"] > 19.9 for m in late.messages)
        assert curves["compare"] is None and curves["compare_q"] is None
        n = len(curves["t_s"])
        assert 500 < n <= 1000 and curves["t_s"][0] == 0.0
        q = np.array([curves["q"][k] for k in "wxyz"]).T
        assert np.linalg.norm(q, axis=1) == pytest.approx(np.ones(n), abs=1e-5)
        for j in range(0, n, 53):
            row = rows[round(curves["t_s"][j], 4)]
            for field in ("accel_mps2", "gyro_radps", "mag_uT"):
                got = [curves[field][k][j] for k in "xyz"]
                assert got == pytest.approx(list(getattr(row, field)), abs=1e-3), (field, j)


@pytest.mark.slow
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


@pytest.mark.slow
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
                assert ack["timeline"]["t_s"] == pytest.approx(sample["t"], abs=1e-6)  # the row stepped to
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


@pytest.mark.parametrize("filter_name", list(FILTERS))
def test_kept_states_give_the_same_as_a_run_from_the_start(recording, filter_name):
    """Every filter has kept states over the recording (Fusion's too: it is re-created from its
    orientation and bias at a row where nothing else it holds differs from a fresh one's)."""
    arrays = load_replay_arrays(recording, on_reject=pytest.fail)
    checkpoints = Checkpoints(arrays, make_filter(filter_name), None)
    checkpoints.build()
    rows = [k for k, _ in checkpoints.kept]
    assert checkpoints.done and rows[0] == 0 and len(rows) == len(arrays) // CHECKPOINT_EVERY_ROWS
    assert all(0 < b - a <= 2 * CHECKPOINT_EVERY_ROWS for a, b in zip(rows, rows[1:]))
    _, qs = straight_run(recording, filter_name)
    for k in (rows[-1] + 3, 1234, rows[1]):
        f, _ = checkpoints.filters_before(k)
        q = f.update(float(arrays.t_s[k]), tuple(arrays.gyro_radps[k]), tuple(arrays.accel_mps2[k]),
                     tuple(arrays.mag_uT[k]))
        assert list(q) == pytest.approx(qs[k].tolist(), abs=1e-9)


@pytest.mark.parametrize("filter_name", list(FILTERS))
def test_a_filter_copies_itself(recording, filter_name):
    """`copy()` gives an independent filter that goes on exactly as the original (or None while its
    state cannot be copied: Fusion's C object, between the rows where it can be re-created)."""
    samples = [s for s, _ in read_recording(recording)]
    _, qs = straight_run(recording, filter_name)
    f = make_filter(filter_name)
    copies = 0
    for i, s in enumerate(samples[:1500]):
        f.update(s.t_s, s.gyro_radps, s.accel_mps2, s.mag_uT)
        if i % 97 or (twin := f.copy()) is None:
            continue
        copies += 1
        assert twin is not f and twin.health() == f.health()
        for j in range(i + 1, i + 200):
            later = samples[j]
            q = twin.update(later.t_s, later.gyro_radps, later.accel_mps2, later.mag_uT)
            assert q == pytest.approx(tuple(qs[j]), abs=1e-12)
    assert copies >= 12  # of 16 tries (Fusion: none during its 3 s start-up ramp)


def test_checkpoint_marks_count_rows_not_recorded_seconds(tmp_path):
    """A 3-row recording whose clock jumps by 5e6 s (a device clock from 0 to Unix time) keeps one
    state: the marks come from the row count, not from the recorded span (5 s marks: a million)."""
    path = tmp_path / "jump.csv"
    with CsvRecorder(path) as rec:
        for t in (0.0, 0.01, 5e6):
            rec.write(ImuSample(t, (0.0, 0.0, 9.81), (0.01, 0.0, 0.0), (20.0, 0.0, -40.0)), None)
    arrays = load_replay_arrays(path, on_reject=pytest.fail)
    tracemalloc.start()
    try:
        checkpoints = Checkpoints(arrays, make_filter("vqf"), make_filter("fusion"))
        checkpoints.build()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert checkpoints.done and [k for k, _ in checkpoints.kept] == [0]
    assert peak < 2_000_000, f"{peak / 1e6:.1f} MB for 3 rows"


@pytest.mark.slow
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


@pytest.mark.slow
@pytest.mark.parametrize("filter_name", ["fusion", "vqf"])
async def test_a_filter_switch_while_playing_resyncs_off_the_event_loop(tmp_path, monkeypatch, filter_name):
    """Switching filter while a long replay plays: the new filter is put where a straight run is at
    the cursor by work in the worker thread (the kept state before the cursor, then the rows played
    meanwhile); the event loop feeds it only the last few rows. Fusion too (it kept states)."""
    path = write_recording(tmp_path / "long.csv", 150.0, rate_hz=400.0)
    times, qs = straight_run(path, filter_name)
    on_loop: list[int] = []  # rows the filters were fed on the event loop's thread
    real_advance = replay_control.advance

    def watched(f, arrays, lo, hi, calibration=None):
        if threading.current_thread() is loop_thread:
            on_loop.append(hi - lo)
        return real_advance(f, arrays, lo, hi, calibration)

    loop_thread = threading.current_thread()
    monkeypatch.setattr(replay_control, "advance", watched)
    first = "complementary" if filter_name != "complementary" else "gyro"
    async with running_gateway(ReplaySource(str(path)), filter_name=first) as gw:
        client, ws = await open_client(gw.url)
        async with ws:
            async with asyncio.timeout(timeout_s(60)):  # the first pass is done: its resync is not measured
                while not gw.feature("replay_control").checkpoints.done:
                    await asyncio.sleep(0.05)
            ack = await client.control(action="seek", t_s=121.3)  # between two kept states
            assert ack["type"] == "ack" and ack["timeline"]["state"] == "playing"
            on_loop.clear()
            await ws.send(json.dumps({"type": "set_filter", "name": filter_name}))
            # a sample from the switched filter that is the straight run's at its time: it was resynced
            def resynced(m) -> bool:
                for s in samples_of(m):
                    k = int(np.searchsorted(times, s["t"], side="right")) - 1
                    if gw.pipeline.filter.name == filter_name and s["t"] > 122.0 and \
                            q_of(s) == pytest.approx(qs[k].tolist(), abs=2e-6):
                        return True
                return False
            await client.until(resynced, timeout=60)
            assert sum(on_loop) <= replay_control.CATCH_UP_ROWS, on_loop


def test_fusion_copies_itself_at_rest_too():
    """At rest Fusion's bias module counts still rows up to its timeout: a twin is brought there."""
    samples = list(Simulator("rest", RATE_HZ, seed=3).samples(20.0))
    reference = make_filter("fusion")
    qs = [reference.update(s.t_s, s.gyro_radps, s.accel_mps2, s.mag_uT) for s in samples]
    f = make_filter("fusion")
    copies = 0
    for i, s in enumerate(samples[:1800]):
        f.update(s.t_s, s.gyro_radps, s.accel_mps2, s.mag_uT)
        if i % 50 or (twin := f.copy()) is None:
            continue
        copies += 1
        assert twin.health() == f.health()
        for j in range(i + 1, i + 200):
            later = samples[j]
            assert twin.update(later.t_s, later.gyro_radps, later.accel_mps2, later.mag_uT) == pytest.approx(qs[j], abs=1e-12)
    assert copies >= 30  # of 36 tries: all but the start-up ramp
