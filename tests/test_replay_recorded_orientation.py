"""A foreign MCAP whose sensor_msgs/msg/Imu has its orientation set (written with mcap-ros2-support's
own writer), replayed through a real gateway and a real WebSocket client: it plays the recorded
orientation, the operator re-filters it from its raw fields (angular velocity, acceleration and the
MagneticField topic) with `set_filter NAME` and plays the recorded one again with `set_filter null`;
a file whose angular velocity is marked unknown says so in one line and is not re-filtered
(gateway/sources/replay.py, gateway/stream.py)."""

from __future__ import annotations

import asyncio
import json

import numpy as np
import pytest

from gateway.filters import make_filter
from gateway.sources.replay import ReplaySource

from conftest import timeout_s
from gateway_harness import running_gateway, samples_of
from test_mcap_foreign import RATE_HZ, expected, write_foreign
from test_replay_control import open_client, q_of

ROWS = 1200  # 6 s at 200 Hz


def straight_run(arrays, name: str) -> np.ndarray:
    """A fresh filter fed every raw row as the live pipeline does (the magnetometer where there is one)."""
    f = make_filter(name)
    out = []
    for i in range(len(arrays)):
        s = arrays.sample(i)
        out.append(f.update(s.t_s, s.gyro_radps, s.accel_mps2, s.mag_uT))
    return np.array(out)


async def config_after(client, ws, request: dict) -> tuple[dict, dict]:
    """Sends a control; its answer, and (for an ack) the config broadcast that follows it."""
    start = len(client.messages)
    await ws.send(json.dumps(request))
    answer = await client.until(lambda m: m["type"] in ("ack", "error"))
    if answer["type"] == "error":
        return answer, {}

    def wanted(m: dict) -> bool:  # (the broadcast may come before the ack or after it)
        return m["type"] == "config" and (m["filter"] is None) == (request["name"] is None)
    config = next((m for m in client.messages[start:] if wanted(m)), None)
    return answer, config or await client.until(wanted)


async def seek_sample(client, t_s: float) -> dict:
    ack = await client.control(action="seek", t_s=t_s)
    assert ack["type"] == "ack", ack
    return await client.sample_with_seq(ack["from_seq"])


async def pass_done(gw, filter_name: str | None) -> None:
    """The background pass over the recording is done for what plays now."""
    async with asyncio.timeout(timeout_s(30)):
        while True:
            cp = gw.feature("replay_control").checkpoints
            if cp is not None and cp.done and cp.arrays is gw.source.arrays and cp.names[0] == filter_name:
                return
            await asyncio.sleep(0.02)


async def test_the_recorded_orientation_plays_and_is_refiltered_from_the_raw_fields_and_back(tmp_path):
    path = tmp_path / "robot.mcap"
    write_foreign(path, ROWS, orientation=True)
    source = ReplaySource(str(path))
    async with running_gateway(source, filter_name="vqf") as gw:
        client, ws = await open_client(gw.url)
        async with ws:
            hello = client.messages[0]
            assert hello["filter"] is None and hello["recorded_orientation"] == {"playing": True, "refilter": None}
            await client.control(action="pause")
            arrays = source.arrays
            t = arrays.t_s
            k = 700
            at = await seek_sample(client, float(t[k]))
            assert q_of(at) == pytest.approx(list(expected(k)[2]), abs=1e-6)  # the file's own orientation
            assert at["accel_mps2"] == pytest.approx(list(expected(k)[0]), abs=1e-4)  # its raw values go along

            # a filter: the raw fields re-filtered (the magnetometer's topic too), as a straight run gives them
            ack, config = await config_after(client, ws, {"type": "set_filter", "name": "vqf"})
            assert ack["type"] == "ack" and ack["name"] == "vqf", ack
            assert config["filter"]["name"] == "vqf"
            assert config["recorded_orientation"] == {"playing": False, "refilter": None}
            await pass_done(gw, "vqf")
            raw = source.arrays
            assert raw.all_raw and (~np.isnan(raw.mag_uT[:, 0])).sum() == ROWS // 4
            qs = straight_run(raw, "vqf")
            for k in (900, 333):
                got = await seek_sample(client, float(t[k]))
                assert q_of(got) == pytest.approx(qs[k].tolist(), abs=2e-6)
                assert q_of(got) != pytest.approx(list(expected(k)[2]), abs=1e-3)  # not the file's
            assert got["health"] is not None and got["health"]["mode"] == "9D"  # the MagneticField topic used

            # and back: the recorded orientation again
            ack, config = await config_after(client, ws, {"type": "set_filter", "name": None})
            assert ack["type"] == "ack" and ack["name"] is None, ack
            assert config["filter"] is None and config["recorded_orientation"]["playing"] is True
            await pass_done(gw, "vqf")
            back = await seek_sample(client, float(t[500]))
            assert q_of(back) == pytest.approx(list(expected(500)[2]), abs=1e-6)
            assert back["health"] is None


async def test_raw_fields_marked_unknown_are_said_in_one_line_and_not_refiltered(tmp_path):
    path = tmp_path / "nogyro.mcap"
    write_foreign(path, 400, orientation=True, gyro=False)
    async with running_gateway(ReplaySource(str(path)), filter_name="vqf") as gw:
        client, ws = await open_client(gw.url)
        async with ws:
            recorded = client.messages[0]["recorded_orientation"]
            assert recorded["playing"] is True and "marked unknown" in recorded["refilter"]
            assert "\n" not in recorded["refilter"] and len(recorded["refilter"]) < 200
            answer, _ = await config_after(client, ws, {"type": "set_filter", "name": "vqf"})
            assert answer["type"] == "error" and answer["error"] == "bad-value"
            assert answer["detail"] == recorded["refilter"]
            assert gw.config()["filter"] is None  # still the recorded orientation
            sample = await client.until(lambda m: bool(samples_of(m)))
            assert samples_of(sample)[0]["gyro_radps"] is None


async def test_a_recording_without_an_orientation_of_its_own_has_none_to_pick(tmp_path):
    path = tmp_path / "robot.mcap"
    write_foreign(path, 400, orientation=False)
    async with running_gateway(ReplaySource(str(path)), filter_name="vqf") as gw:
        client, ws = await open_client(gw.url)
        async with ws:
            assert client.messages[0]["recorded_orientation"] is None
            assert client.messages[0]["filter"]["name"] == "vqf"
            answer, _ = await config_after(client, ws, {"type": "set_filter", "name": None})
            assert answer["type"] == "error" and '"name" must be one of' in answer["detail"]
            assert "own orientation" not in answer["detail"]
            assert RATE_HZ == 200
