"""`serial:PATH_OR_URL[@BAUD]`: a serial port (or any pyserial URL). A reader thread owns the port;
events reach asyncio through a queue.

- The format is told apart from the first bytes (`decoders/detect.py`): protocol v1 frames, the
  thesis firmware's `w x y z` lines, or CSV text. Whatever came before the first valid unit (the
  UNO's boot after the DTR reset on open, line noise) is discarded: that is the resync.
- A device path is opened with `exclusive=True`, so a second program cannot interleave reads.
- When the port goes away (unplug; a pty whose master closed) the source reports `lost`, reopens
  the same path with back-off (0.25 s doubling to 2 s), and reports `reconnected` once it is open.
  Viewers stay connected meanwhile. Sequence numbers keep rising across the replug (the decoder
  treats the board's restart as a reset and continues the widened counter).
- `raw_capture`: every byte read, exactly as it came, appended to a file (for bug reports;
  `raw:FILE` plays it back).
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import AsyncIterator
from typing import BinaryIO

import serial

from ..decoders.detect import AutoDecoder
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

    def __init__(self, url: str, baud: int = 115200, spec: str = "", description: str = "",
                 raw_capture: BinaryIO | None = None) -> None:
        self.url = url
        self.baud = baud
        self.spec = spec or f"serial:{url}@{baud}"
        self.description = description or f"serial port {url} at {baud} baud"
        self.decoder = AutoDecoder()
        self.raw_capture = raw_capture
        self.bytes_read = 0
        self.reconnects = 0
        self.dropped_events = 0
        try:
            self._port: serial.SerialBase | None = open_port(url, baud)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise SourceError(f"serial: cannot open {url}: {exc}") from None

    @property
    def sends_fused_quaternions(self) -> bool | None:
        return self.decoder.sends_fused_quaternions

    def stats(self) -> dict:
        return {"format": self.decoder.format, "bytes_read": self.bytes_read, "reconnects": self.reconnects,
                "dropped_events": self.dropped_events, **self.decoder.stats()}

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
                self.reconnects += 1
            emit(SourceStatus(state, self.description))
            try:  # (pyserial's open() already flushed the input; the decoder resyncs on its own)
                while not stop.is_set():
                    data = port.read(max(1, port.in_waiting))
                    if not data:
                        continue
                    self.bytes_read += len(data)
                    if self.raw_capture is not None:
                        self._capture(data)
                    for sample in self.decoder.feed(data, t_s=time.monotonic() - t0):
                        emit(sample)
                    reply = self.decoder.data_to_send()
                    if reply:
                        port.write(reply)
            except (serial.SerialException, OSError) as exc:
                emit(SourceStatus("lost", f"{self.url}: {exc}"))
                state = "reconnected"
            finally:
                port.close()
                port = None

    def _capture(self, data: bytes) -> None:
        try:
            self.raw_capture.write(data)
            self.raw_capture.flush()
        except OSError as exc:  # disk full: stop capturing, keep streaming, keep what was written
            print(f"imuscope: raw capture stopped: {exc}", flush=True)
            self.raw_capture = None
