"""A viewer that never reads neither stops another viewer's stream nor grows the gateway's memory."""

import asyncio
import base64
import json
import os
import socket

import pytest
from websockets.asyncio.client import connect

from gateway.serve.hub import Hub
from gateway.sources.simulated import SimulatorSource

from conftest import timeout_s
from gateway_harness import ask, next_message, running_gateway, samples_of


def stalled_viewer(port: int) -> socket.socket:
    """A raw client that completes the WebSocket handshake and then never reads again."""
    s = socket.socket()
    s.settimeout(timeout_s(10))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.connect(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET /ws HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
    response = b""
    while b"\r\n\r\n" not in response:
        response += s.recv(1)
    assert response.startswith(b"HTTP/1.1 101"), response
    return s


@pytest.mark.slow
async def test_a_stalled_viewer_is_capped_then_cut_while_another_sees_every_sample():
    hub = Hub(buffer_cap_bytes=32 * 1024, stall_timeout_s=1.0)
    async with running_gateway(SimulatorSource("motion", 2000.0), hub=hub) as gw:
        port = int(gw.url.rsplit(":", 1)[1].split("/")[0])
        async with connect(gw.url) as good:
            await good.recv()  # hello
            stalled = await asyncio.to_thread(stalled_viewer, port)  # blocking: off the loop
            peak_buffer = 0
            seqs = []
            cut_after = None
            loop = asyncio.get_running_loop()
            started = loop.time()
            async with asyncio.timeout(timeout_s(30)):
                while loop.time() - started < 8.0:
                    seqs += [s["seq"] for s in samples_of(json.loads(await good.recv()))]
                    for viewer in hub.viewers.values():
                        if viewer.connection.transport is not None:
                            peak_buffer = max(peak_buffer, viewer.connection.transport.get_write_buffer_size())
                    if cut_after is None and hub.stats.viewers_cut:
                        cut_after = loop.time() - started
            stalled.close()
    assert hub.stats.viewers_cut == 1 and cut_after is not None
    assert hub.stats.messages_skipped > 0
    # the send buffer never exceeds the cap by more than one batch message (~10 kB at 2 kHz)
    assert peak_buffer <= 32 * 1024 + 20_000
    # the good viewer missed nothing
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    assert len(seqs) > 2000 * 8 * 0.6


async def _live_samples(ws, count: int) -> list[dict]:
    got = []
    async with asyncio.timeout(timeout_s(10)):
        while len(got) < count:
            got += samples_of(json.loads(await ws.recv()))
    return got


async def test_viewers_choose_fields_and_rate_and_the_full_stream_stays_whole():
    async with running_gateway(SimulatorSource("motion", 200.0)) as gw:
        async with connect(gw.url) as full, connect(gw.url + "?fields=q") as compact, \
                connect(gw.url + "?fields=q&rate=20") as slow:
            for ws in (full, compact, slow):
                assert json.loads(await ws.recv())["type"] == "hello"
                assert json.loads(await ws.recv())["type"] == "history"
            full_samples = await _live_samples(full, 200)
            compact_samples = await _live_samples(compact, 200)
            slow_samples = await _live_samples(slow, 20)
    assert all(b["seq"] == a["seq"] + 1 for a, b in zip(full_samples, full_samples[1:]))  # every sample
    assert "accel_mps2" in full_samples[0] and "euler_deg" in full_samples[0]
    assert set(compact_samples[0]) == {"type", "seq", "t", "rx", "q"}
    assert all(b["seq"] == a["seq"] + 1 for a, b in zip(compact_samples, compact_samples[1:]))
    gaps = [b["t"] - a["t"] for a, b in zip(slow_samples, slow_samples[1:])]
    assert 0.045 <= sum(gaps) / len(gaps) <= 0.055  # 20 Hz of a 200 Hz stream, by sensor time


@pytest.mark.slow
async def test_a_fields_q_viewer_gets_both_filters_health_in_stats_while_comparing():
    """Compact samples carry no health: the once-a-second stats carries the main filter's and the
    comparison's, so the chips of a viewer with its charts hidden stay live."""
    async with running_gateway(SimulatorSource("motion", 100.0)) as gw:
        async with connect(gw.url) as op, connect(gw.url + "?fields=q") as compact:
            await op.recv(), await compact.recv()
            ack, _ = await ask(op, {"type": "compare", "name": "gyro"})
            assert ack["type"] == "ack", ack
            sample = samples_of(await next_message(
                compact, lambda m: any(s["seq"] >= ack["from_seq"] for s in samples_of(m))))[-1]
            assert "q2" in sample and "health" not in sample and "health2" not in sample
            stats = await next_message(compact, lambda m: m["type"] == "stats" and m["compare_health"] is not None)
            assert stats["compare_health"]["mode"] == "gyro" and stats["compare_health"]["heading"] == "none"
            assert stats["filter_health"]["mode"] in ("6D", "9D")
            ack, _ = await ask(op, {"type": "compare", "name": None})
            await next_message(compact, lambda m: m["type"] == "config" and m["compare"] is None)
            stats = await next_message(compact, lambda m: m["type"] == "stats")
            assert stats["compare_health"] is None and stats["filter_health"] is not None


async def test_a_bad_subscription_is_refused_at_the_handshake():
    from websockets.exceptions import InvalidStatus
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw:
        for query in ("?fields=everything", "?rate=0", "?rate=fast", "?rate=1e9"):
            try:
                async with connect(gw.url + query):
                    raise AssertionError(f"{query} was accepted")
            except InvalidStatus as exc:
                assert exc.response.status_code == 400


def test_one_frame_is_built_per_message_and_written_to_every_viewer():
    """The same bytes reach every transport (no per-connection framing)."""
    from websockets.protocol import State

    class Transport:
        def __init__(self):
            self.written = []

        def is_closing(self):
            return False

        def get_write_buffer_size(self):
            return 0

        def write(self, data):
            self.written.append(data)

    class Connection:
        def __init__(self):
            self.transport = Transport()
            self.protocol = type("P", (), {"state": State.OPEN})()

    hub = Hub()
    viewers = [Connection() for _ in range(3)]
    for v in viewers:
        hub.add(v)
    hub.publish({"type": "status", "state": "connected", "detail": "", "rx": 1.0})
    frames = [v.transport.written[0] for v in viewers]
    assert frames[0] is frames[1] is frames[2]
    assert frames[0][0] == 0x81 and json.loads(frames[0][2:])["type"] == "status"
