"""`/foxglove` on the gateway's own port: the Foxglove WebSocket server of `--foxglove` (foxglove-sdk,
which checks no token, Host or Origin, so it listens on loopback only) reached through the gateway's
own access rules. A client (Foxglove, Lichtblick) connects to `ws(s)://HOST:PORT/foxglove?token=...`;
the gateway checks Host, Origin, token and a connection slot exactly as for `/ws`, then passes the
Foxglove protocol's messages through unchanged, both ways, to the loopback server.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Sequence

from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake

ROUTE = "/foxglove"
# the sdk's name for the protocol first; the older name of the same protocol for older clients
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
UPSTREAM_SUBPROTOCOL = "foxglove.sdk.v1"
MAX_UPSTREAM_MESSAGE_BYTES = 2**24  # the sdk's serverInfo/advertise with schemas can be large


def choose_subprotocol(offered: Sequence[str]) -> str | None:
    """The subprotocol to answer a Foxglove client with, of those it offers."""
    return next((name for name in SUBPROTOCOLS if name in offered), None)


async def _pump(source, sink) -> None:
    with contextlib.suppress(ConnectionClosed):
        async for message in source:
            await sink.send(message)


async def relay(connection, upstream_port: int) -> None:
    """Passes messages between a client and the loopback Foxglove server until either side closes."""
    try:
        async with connect(f"ws://127.0.0.1:{upstream_port}", subprotocols=[UPSTREAM_SUBPROTOCOL],
                           max_size=MAX_UPSTREAM_MESSAGE_BYTES, compression=None, open_timeout=5) as upstream:
            down = asyncio.ensure_future(_pump(upstream, connection))
            up = asyncio.ensure_future(_pump(connection, upstream))
            try:
                await asyncio.wait([down, up], return_when=asyncio.FIRST_COMPLETED)
            finally:
                for task in (down, up):
                    task.cancel()
                await asyncio.gather(down, up, return_exceptions=True)
    except (OSError, InvalidHandshake, TimeoutError):
        await connection.close(1011, "the Foxglove server is not reachable")
