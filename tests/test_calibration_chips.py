"""A calibration remembers the sensors of the board it was made on (the INFO's chip ids) and is not
applied to a board with other sensors under the same device name: the real firmware in simavr, first
with its L3GD20H gyro (WHO_AM_I 0xd7), then with an L3GD20 (0xd4) on the same device, through the
gateway's command line and a WebSocket operator."""

import asyncio
import json

import pytest
from websockets.asyncio.client import connect

from gateway.calibration import store
from gateway.calibration.apply import Calibration

from conftest import timeout_s
from gateway_harness import samples_of

pytestmark = pytest.mark.external  # simavr and the AVR toolchain


async def _until(ws, predicate, what: str, seconds: float = 30.0) -> dict:
    async with asyncio.timeout(timeout_s(seconds)):
        while True:
            message = json.loads(await ws.recv())
            if predicate(message):
                return message


async def _ask(ws, request: dict) -> dict:
    await ws.send(json.dumps(request))
    return await _until(ws, lambda m: m["type"] in ("ack", "error"), f"the answer to {request}")


async def _calibrate_gyro_and_save(url: str) -> None:
    async with connect(url) as ws:
        await _until(ws, lambda m: m["type"] == "status" and "WHO_AM_I" in m["detail"], "the board's INFO")
        await _until(ws, lambda m: bool(samples_of(m)), "a sample after it")
        assert (await _ask(ws, {"type": "calibrate", "action": "start", "step": "gyro"}))["type"] == "ack"
        await _until(ws, lambda m: m["type"] == "calibration" and m["state"] == "done", "the gyro step done", 60)
        assert (await _ask(ws, {"type": "calibrate", "action": "save"}))["type"] == "ack"


async def _config_after_info(url: str) -> tuple[dict, dict | None]:
    async with connect(url) as ws:
        hello = await _until(ws, lambda m: m["type"] == "hello", "hello")
        info = await _until(ws, lambda m: m["type"] == "status" and "WHO_AM_I" in m["detail"], "the board's INFO")
        await _until(ws, lambda m: bool(samples_of(m)), "a sample after it")
        await ws.send(json.dumps({"type": "calibrate", "action": "status"}))  # (broadcast before the ack)
        status = await _until(ws, lambda m: m["type"] == "calibration", "the calibration's state")
        return hello, {"info": info["detail"], "status": status}


def test_a_calibration_made_on_one_board_is_not_applied_to_a_board_with_other_sensors(gateway_process, tmp_path):
    path = tmp_path / "board.json"
    g = gateway_process("--source", "firmware-sim:rest", "--calibration", str(path))
    asyncio.run(_calibrate_gyro_and_save(g.ws_url))
    g.stop()
    saved = store.load(path)
    assert saved.chips == "a33-gd7-m48" and saved.gyro_offset_radps is not None  # the L3GD20H board's sensors

    # the same board again: applied
    g = gateway_process("--source", "firmware-sim:rest", "--calibration", str(path))
    _, seen = asyncio.run(_config_after_info(g.ws_url))
    assert seen["status"]["applied"] is True and seen["status"]["summary"]["gyro"] is True
    out = g.stop()
    assert "other sensors" not in out

    # another board (its gyro an L3GD20) under the same device name: not applied, said on the console and to viewers
    g = gateway_process("--source", "firmware-sim:rest,l3gd20", "--calibration", str(path))
    _, seen = asyncio.run(_config_after_info(g.ws_url))
    assert "gyro 0x6b (WHO_AM_I 0xd4)" in seen["info"]
    status = seen["status"]
    assert status["applied"] is False and status["summary"] is None and status["stored"]["gyro"] is True
    assert "made on a board with other sensors (a33-gd7-m48; this board: a33-gd4-m48)" in status["message"]
    out = g.stop()
    assert ("calibration: the saved calibration of device 'firmware-sim-rest' was made on a board with other "
            "sensors (a33-gd7-m48; this board: a33-gd4-m48): not applied to this run; calibrate this board") in out, out
    assert store.load(path).chips == "a33-gd7-m48"  # the file is kept as it was


def test_the_chips_are_checked_when_a_file_is_read():
    cal = Calibration(device="d", chips="a33-gd7-m48")
    assert Calibration.from_json(cal.to_json()).chips == "a33-gd7-m48"
    assert "board" not in Calibration(device="d").to_json()  # (unknown: files as before)
    for bad in ("A33", "a33-gd7-m48; rm", 7, None):
        with pytest.raises(Exception, match="board.chips must read like a33-gd7-m48"):
            Calibration.from_json({**cal.to_json(), "board": {"chips": bad}})
