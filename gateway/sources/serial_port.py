"""`serial:PATH_OR_URL[@BAUD]`: a serial port (or any pyserial URL) carrying the thesis firmware's
`w x y z` lines. A reader thread owns the port; events reach asyncio through a queue.

When the port goes away (unplug; a pty whose master closed) the source reports `lost`, reopens
the same path with back-off, and reports `reconnected` when data flows again.
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import AsyncIterator

import serial

from ..decoders.thesis_lines import ThesisLineDecoder
from ..sample import ImuSample
from .base import Source, SourceError, SourceEvent, SourceStatus

READ_TIMEOUT_S = 0.1
BACKOFF_START_S = 0.25
BACKOFF_MAX_S = 2.0
QUEUE_LIMIT = 10_000


def open_port(url: str, baud: int) -> serial.SerialBase:
    """Opens a device path exclusively, or any pyserial URL (loop://, socket://, spy://...)."""
    if "://" in url:
        return serial.serial_for_url(url, baudrate=baud, timeout=READ_TIMEOUT_S)
    return serial.Serial(url, baudrate=baud, timeout=READ_TIMEOUT_S, exclusive=True)


class SerialSource(Source):
    kind = "serial"
    sends_fused_quaternions = True  # the thesis firmware's lines (binary frames come with protocol v1)

    def __init__(self, url: str, baud: int = 115200, spec: str = "", description: str = "") -> None:
        self.url = url
        self.baud = baud
        self.spec = spec or f"serial:{url}@{baud}"
        self.description = description or f"serial port {url} at {baud} baud"
        self.decoder = ThesisLineDecoder()
        self.dropped_events = 0
        try:
            self._port: serial.SerialBase | None = open_port(url, baud)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise SourceError(f"serial: cannot open {url}: {exc}") from None

    async def events(self) -> AsyncIterator[SourceEvent]:
        loop = asyncio.get_running_loop()
        queue: asyncio.Queue[SourceEvent] = asyncio.Queue()
        stop = threading.Event()

        def emit(event: SourceEvent) -> None:
            def put() -> None:
                if queue.qsize() < QUEUE_LIMIT:
                    queue.put_nowait(event)
                else:
                    self.dropped_events += 1
            try:
                loop.call_soon_threadsafe(put)
            except RuntimeError:  # the loop closed under us: the source is shutting down
                stop.set()

        reader = threading.Thread(target=self._read_loop, args=(emit, stop), name="serial-reader", daemon=True)
        reader.start()
        try:
            while True:
                yield await queue.get()
        finally:
            stop.set()
            reader.join(timeout=2 * READ_TIMEOUT_S)  # it notices `stop` within one read timeout

    def _read_loop(self, emit, stop: threading.Event) -> None:
        t0 = time.monotonic()
        port = self._port
        self._port = None
        state = "connected"
        backoff = BACKOFF_START_S
        while not stop.is_set():
            if port is None:
                try:
                    port = open_port(self.url, self.baud)
                except (serial.SerialException, OSError):
                    stop.wait(backoff)
                    backoff = min(BACKOFF_MAX_S, backoff * 2)
                    continue
                backoff = BACKOFF_START_S
            emit(SourceStatus(state, self.description))
            try:
                while not stop.is_set():
                    data = port.read(max(1, port.in_waiting))
                    if not data:
                        continue
                    t_s = time.monotonic() - t0
                    for q in self.decoder.feed(data):
                        emit(ImuSample(t_s=t_s, quat=q))
            except (serial.SerialException, OSError) as exc:
                emit(SourceStatus("lost", f"{self.url}: {exc}"))
                state = "reconnected"
            finally:
                port.close()
                port = None
