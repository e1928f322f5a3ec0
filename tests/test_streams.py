"""Several devices at once: each source a named stream on the same port."""

import asyncio
import json
import subprocess
import sys

import pytest
from websockets.asyncio.client import connect
from websockets.exceptions import InvalidStatus

from conftest import ROOT, timeout_s


def test_two_sources_are_two_named_streams(gateway_process):
    g = gateway_process("--source", "desk=sim:rest", "--source", "sim:motion@200")
    g.wait_for_line("streams:")

    async def hello_of(query):
        async with connect(g.ws_url + query) as ws:
            return json.loads(await ws.recv())

    async def go():
        default, desk, other = await asyncio.gather(hello_of(""), hello_of("?stream=desk"), hello_of("?stream=sim"))
        try:
            await hello_of("?stream=nope")
            refused = None
        except InvalidStatus as exc:
            refused = exc.response.status_code
        return default, desk, other, refused

    default, desk, other, refused = asyncio.run(go())
    assert [s["name"] for s in desk["streams"]] == ["desk", "sim"]
    assert default["stream"] == "desk" and desk["source"]["spec"] == "sim:rest"
    assert other["stream"] == "sim" and other["sample_rate_hz"] == 200.0
    assert refused == 404


@pytest.mark.slow
def test_options_for_one_source_refuse_several():
    for args in (["--record", "x.csv"], ["--device", "a"]):
        r = subprocess.run([sys.executable, "-m", "gateway", "--source", "sim", "--source", "sim", *args],
                           cwd=ROOT, capture_output=True, text=True, timeout=timeout_s(30))
        assert r.returncode == 2 and "one --source" in r.stderr
    r = subprocess.run([sys.executable, "-m", "gateway", "--source", "a=sim", "--source", "a=sim"],
                       cwd=ROOT, capture_output=True, text=True, timeout=timeout_s(30))
    assert r.returncode == 2 and "used twice" in r.stderr
