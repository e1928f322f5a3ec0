"""The anchor of the fan-out benchmark: the least a Python server can do to broadcast the same stream.

    python -m benchmarks.fanout_anchor RATE_HZ MESSAGE_BYTES BATCH_S

It accepts WebSocket viewers (websockets' handshake), sends each a hello, and then produces
RATE_HZ samples a second shaped like the gateway's sample message (seq, t, rx, padded to
MESSAGE_BYTES); every BATCH_S (the gateway's batch interval for that many viewers) it writes what
is due as one message to every viewer's transport: encoded once, framed once, no caps, no filter.
Whatever the gateway costs beyond this is the gateway's own. Prints `listening PORT`.
"""

from __future__ import annotations

import asyncio
import json
import sys
import time

from websockets.asyncio.server import serve
from websockets.frames import Frame, Opcode
from websockets.protocol import State


def sample(seq: int, t: float, size: int) -> dict:
    head = {"type": "sample", "seq": seq, "t": round(t, 6), "rx": round(time.time(), 6), "pad": ""}
    head["pad"] = "x" * max(0, size - len(json.dumps(head, separators=(",", ":"))))
    return head


def message(samples: list[dict]) -> bytes:
    body = samples[0] if len(samples) == 1 else {"type": "samples", "samples": samples}
    return json.dumps(body, separators=(",", ":")).encode()


async def main(rate_hz: float, size: int, batch_s: float) -> None:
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
            due = int((loop.time() - start) * rate_hz) + 1
            if due > seq:
                batch = [sample(n, n / rate_hz, size) for n in range(seq, due)]
                seq = due
                frame = Frame(Opcode.TEXT, message(batch)).serialize(mask=False, extensions=[])
                for connection in viewers:
                    if connection.protocol.state is State.OPEN:
                        connection.transport.write(frame)
            await asyncio.sleep(batch_s)


if __name__ == "__main__":
    try:
        asyncio.run(main(float(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])))
    except KeyboardInterrupt:
        pass
