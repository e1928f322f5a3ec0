"""A gateway that takes another gateway's stream as its source, and shares it on: relay of a relay."""

import asyncio
import json

import pytest
from websockets.asyncio.client import connect

from gateway.serve.access import AccessPolicy
from gateway.sources import SourceError, open_source
from gateway.sources.relay import RelaySource
from gateway.sources.simulated import SimulatorSource

from conftest import free_port, timeout_s
from gateway_harness import running_gateway, samples_of


async def _samples(url, count, timeout=15):
    got, statuses = [], []
    async with connect(url, max_size=2**24) as ws:
        hello = json.loads(await ws.recv())
        async with asyncio.timeout(timeout_s(timeout)):
            while len(got) < count:
                m = json.loads(await ws.recv())
                got += samples_of(m)
                if m["type"] == "status":
                    statuses.append(m)
    return hello, got, statuses


@pytest.mark.slow
async def test_a_relay_of_a_relay_passes_the_orientation_on_unchanged():
    access = AccessPolicy(share=True)
    async with running_gateway(SimulatorSource("motion", 100.0), access=access) as a:
        upstream = f"{a.url}?token={access.viewer_token}"
        async with running_gateway(RelaySource(upstream)) as b:
            async with running_gateway(RelaySource(b.url)) as c:
                (hello, at_c, _), (_, at_a, _) = await asyncio.gather(
                    _samples(c.url, 200), _samples(a.url + "?token=" + access.viewer_token, 300))
    assert hello["source"]["kind"] == "relay" and hello["filter"] is None
    assert access.viewer_token not in json.dumps(hello)  # the token is never shown
    seqs = [s["seq"] for s in at_c]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    by_seq = {s["seq"]: s for s in at_a}
    common = [s for s in at_c if s["seq"] in by_seq]
    assert len(common) > 50
    for s in common:
        assert s["q"] == pytest.approx(by_seq[s["seq"]]["q"], abs=2e-6)
        assert s["t"] == by_seq[s["seq"]]["t"] and s["accel_mps2"] == by_seq[s["seq"]]["accel_mps2"]


async def test_a_relay_reports_a_lost_upstream_and_comes_back():
    port = free_port()
    relay = RelaySource(f"ws://127.0.0.1:{port}/ws")
    async with running_gateway(relay) as b:
        async with connect(b.url) as viewer:
            await viewer.recv()
            async with asyncio.timeout(timeout_s(10)):
                while True:  # nobody upstream yet: lost
                    m = json.loads(await viewer.recv())
                    if m["type"] == "status" and m["state"] == "lost":
                        break
            from gateway.assemble import assemble_stream  # the upstream starts on that port
            from gateway.serve.server import serve_streams
            upstream = assemble_stream(SimulatorSource("rest", 100.0), filter_name="complementary")
            task = asyncio.create_task(serve_streams([upstream], "127.0.0.1", port))
            try:
                async with asyncio.timeout(timeout_s(15)):
                    while True:
                        m = json.loads(await viewer.recv())
                        if samples_of(m):
                            break
            finally:
                task.cancel()
                await asyncio.gather(task, return_exceptions=True)


def test_a_wrong_relay_url_is_a_clear_error():
    with pytest.raises(SourceError, match="ws://HOST:PORT"):
        open_source("ws://")
