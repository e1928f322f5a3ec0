"""Serial link recovery: a serial protocol stream at 200 Hz over a pty reached through a stable
symlink (like /dev/serial/by-id); the pty is unplugged, replugged 0.5 s later, and the time from
the replug to the first new sample at a WebSocket viewer is measured, several times."""

from __future__ import annotations

import asyncio
import json
import os
import select
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

from websockets.asyncio.client import connect

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from gateway.decoders import serial_protocol as p  # noqa: E402
from gateway.sources.serial_port import SerialSource  # noqa: E402
from gateway_harness import running_gateway, samples_of  # noqa: E402
from conftest import PtyPort  # noqa: E402
from test_serial_link import BOOT, INFO_WIRE, sample_frame  # noqa: E402


class Board(threading.Thread):
    """Writes INFO then SAMPLE frames at 200 Hz into whatever pty is plugged in, reboots on replug,
    and answers GET_INFO like the firmware (the gateway asks when its port opened after the boot INFO)."""

    def __init__(self, pty: PtyPort) -> None:
        super().__init__(daemon=True)
        self.pty, self.plugged, self.stop = pty, threading.Event(), threading.Event()
        self.plugged.set()

    def run(self) -> None:
        while not self.stop.is_set():
            self.plugged.wait()
            seq, boot = 0, True
            commands = p.FrameDecoder(p.HOST_TYPES)
            while self.plugged.is_set() and not self.stop.is_set():
                try:
                    if select.select([self.pty.master], [], [], 0)[0]:
                        asked = commands.feed(os.read(self.pty.master, 256))
                        boot = boot or any(getattr(f, "command", None) == p.FrameType.GET_INFO for f in asked)
                    if boot:
                        self.pty.write(BOOT + INFO_WIRE)
                        boot = False
                    self.pty.write(p.encode(sample_frame(seq, 5000 * seq)))
                except OSError:
                    pass
                seq += 1
                time.sleep(0.005)


async def measure(replugs: int = 5) -> dict[str, float]:
    recoveries = []
    with tempfile.TemporaryDirectory() as tmp:
        pty = PtyPort(Path(tmp) / "ttyIMU")
        board = Board(pty)
        board.start()
        async with running_gateway(SerialSource(str(pty.link), 115200)) as gw:
            async with connect(gw.url, max_size=2**22) as ws:
                await ws.recv()
                for _ in range(replugs):
                    await asyncio.sleep(1.0)
                    board.plugged.clear()
                    await asyncio.sleep(0.05)
                    pty.unplug()
                    await asyncio.sleep(0.5)
                    pty.plug()
                    replugged = time.monotonic()
                    board.plugged.set()
                    last_seq = None
                    while True:  # first sample after the board's reboot (a widened seq after the reset)
                        m = json.loads(await asyncio.wait_for(ws.recv(), 10))
                        if m["type"] == "status" and m["state"] == "reconnected":
                            last_seq = -1
                        if last_seq is not None and samples_of(m):
                            recoveries.append(time.monotonic() - replugged)
                            break
        board.stop.set()
        board.plugged.set()
        pty.close()
    return {"replugs": float(replugs), "recovery median s": statistics.median(recoveries),
            "recovery max s": max(recoveries), "recovery min s": min(recoveries)}


def run() -> dict[str, float]:
    return asyncio.run(measure())


if __name__ == "__main__":
    for k, v in run().items():
        print(f"{k:24s} {v:8.3f}")
