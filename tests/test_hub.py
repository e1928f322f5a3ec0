"""A viewer that never reads neither stops another viewer's stream nor grows the gateway's memory."""

import asyncio
import base64
import json
import os
import socket

from websockets.asyncio.client import connect

from gateway.hub import Hub
from gateway.sources.simulated import SimulatorSource

from gateway_harness import running_gateway, samples_of


def stalled_viewer(port: int) -> socket.socket:
    """A raw client that completes the WebSocket handshake and then never reads again."""
    s = socket.socket()
    s.settimeout(10)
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
            async with asyncio.timeout(30):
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
