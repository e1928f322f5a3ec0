"""The anchor of the fan-out benchmark: the least a Python server can do to broadcast the same stream.

    python -m benchmarks.fanout_anchor RATE_HZ MESSAGE_BYTES

It accepts WebSocket viewers (websockets' handshake), sends each a hello, and then RATE_HZ times a
second writes one message shaped like the gateway's sample message (seq, t, rx, padded to
MESSAGE_BYTES) to every viewer's transport: encoded once, framed once, no caps, no batching, no
filter. Whatever the gateway costs beyond this is the gateway's own. Prints `listening PORT`.
"""

from __future__ import annotations

import asyncio
import json
import sys
import time

from websockets.asyncio.server import serve
from websockets.frames import Frame, Opcode
from websockets.protocol import State


def sample_message(seq: int, t: float, size: int) -> bytes:
    head = {"type": "sample", "seq": seq, "t": round(t, 6), "rx": round(time.time(), 6), "pad": ""}
    text = json.dumps(head, separators=(",", ":"))
    head["pad"] = "x" * max(0, size - len(text))
    return json.dumps(head, separators=(",", ":")).encode()


async def main(rate_hz: float, size: int) -> None:
    viewers = set()

    async def handler(connection):
        await connection.send(json.dumps({"type": "hello", "protocol": 1}))
        viewers.add(connection)
        try:
            await connection.wait_closed()
        finally:
            viewers.discard(connection)

    async with serve(handler, "127.0.0.1", 0, compression=None, max_size=4096) as server:
        print(f"listening {server.sockets[0].getsockname()[1]}", flush=True)
        loop = asyncio.get_running_loop()
        start, seq = loop.time(), 0
        while True:
            frame = Frame(Opcode.TEXT, sample_message(seq, seq / rate_hz, size)).serialize(mask=False, extensions=[])
            for connection in viewers:
                if connection.protocol.state is State.OPEN:
                    connection.transport.write(frame)
            seq += 1
            await asyncio.sleep(max(0.0, start + seq / rate_hz - loop.time()))


if __name__ == "__main__":
    try:
        asyncio.run(main(float(sys.argv[1]), int(sys.argv[2])))
    except KeyboardInterrupt:
        pass
