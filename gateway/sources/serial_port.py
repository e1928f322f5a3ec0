"""`serial:PATH_OR_URL[@BAUD]`: a serial port (or any pyserial URL). A reader thread owns the port;
events reach asyncio through a queue.

- The format is told apart from the first bytes (`decoders/detect.py`): serial protocol frames, the
  thesis firmware's `w x y z` lines, or CSV text. Whatever came before the first valid unit (the
  UNO's boot after the DTR reset on open, line noise) is discarded: that is the resync.
- A device path is opened with `exclusive=True`, so a second program cannot interleave reads.
- When the port goes away (unplug; a pty whose master closed) the source reports `lost`, reopens
  the same path with back-off (0.25 s doubling to 2 s), and reports `reconnected` once it is open.
  Viewers stay connected meanwhile. Sequence numbers keep rising across the replug (the decoder
  treats the board's restart as a reset and continues the widened counter).
- `raw_capture`: every byte read, exactly as it came, appended to a file (for bug reports;
  `raw:FILE` plays it back).
- `device_link` (`gateway/device/link.py`): the rate and full scales asked for (command line,
  dashboard) go to a serial protocol board from this thread, after its INFO and again after a reset or
  a replug; what the board answered becomes a status. A board that speaks another format is told
  apart once, in a status.
- Events come in the order their bytes came, also within one read: the format (`SourceFormat`,
  emitted here when the decoder learns or changes it) before its first samples, a new INFO's
  statuses before the samples after it.
"""

from __future__ import annotations

import asyncio
import os
import re
import stat
import threading
import time
from collections.abc import AsyncIterator
from pathlib import Path
from typing import BinaryIO

import serial

from ..decoders.detect import AutoDecoder
from ..decoders.serial_protocol import InfoFrame, SerialProtocolDecoder
from ..device.link import DeviceLink
from .usb_identity import PortLookup, board_name, lookup_device_id, port_info, usb_device_id
from .port_errors import BUSY, DENIED, IN_USE, open_problem, permission_advice
from .base import Source, SourceError, SourceEvent, SourceFormat, SourceStatus, split_at

READ_TIMEOUT_S = 0.1
BACKOFF_START_S = 0.25
BACKOFF_MAX_S = 2.0
QUEUE_LIMIT = 10_000
MAX_BAUD = 2**31 - 1  # pyserial hands a rate off the standard list to Linux's termios2 as a C int
DEFAULT_BAUD = 115200


def baud_of_spec(text: str | None, spec: str) -> int:
    """The BAUD of a spec (`...@BAUD`): decimal digits only, from 1 to MAX_BAUD; DEFAULT_BAUD if none."""
    if text is None:
        return DEFAULT_BAUD
    if not (text.isascii() and text.isdigit() and len(text) <= len(str(MAX_BAUD)) and 1 <= int(text) <= MAX_BAUD):
        raise SourceError(f"--source {spec[:80]!r}: BAUD must be a number from 1 to {MAX_BAUD} "
                          f"(whole baud), got {text[:20]!r}")
    return int(text)


def open_port(url: str, baud: int) -> serial.SerialBase:
    """Opens a device path exclusively, or any pyserial URL (loop://, socket://, spy://...)."""
    if "://" in url:
        return serial.serial_for_url(url, baudrate=baud, timeout=READ_TIMEOUT_S)
    return serial.Serial(url, baudrate=baud, timeout=READ_TIMEOUT_S, exclusive=True)


def why_not_opened(url: str, exc: Exception) -> str:
    """The reason a port did not open, in words: a path that is no serial port says what it is, a
    port another program holds names the likely one (port_errors.py, from each OS's error)."""
    if "://" in url:
        return str(exc)
    problem = open_problem(exc)
    if problem == BUSY:
        return IN_USE
    if problem == DENIED:
        return f"no permission ({permission_advice()})"
    try:
        mode = os.stat(url).st_mode
    except OSError:
        return str(exc)
    if stat.S_ISREG(mode):
        return "a regular file, not a serial port"
    if stat.S_ISDIR(mode):
        return "a directory, not a serial port"
    if stat.S_ISCHR(mode) and not _is_tty(url):
        return "a device that is not a terminal (tty), so not a serial port"
    return str(exc)


def _is_tty(path: str) -> bool:
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))  # (POSIX flags)
    except OSError:
        return True  # cannot tell: keep pyserial's own reason
    try:
        return os.isatty(fd)
    finally:
        os.close(fd)


def device_summary(info: InfoFrame | None) -> dict | None:
    """What a serial protocol board reported in its INFO frame, as plain JSON (None before any INFO)."""
    if info is None:
        return None
    return {
        "firmware": ".".join(map(str, info.fw_version)), "protocol": info.protocol_version,
        "sample_rate_hz": info.sample_rate_hz, "baud": info.baud,
        "accel": {"addr": info.accel.addr, "id": info.accel.id, "odr_hz": info.accel.odr_hz,
                  "fs_g": info.accel.fs_g, "lsb_per_g": info.accel.lsb_per_g} if info.has_accel else None,
        "gyro": {"addr": info.gyro.addr, "whoami": info.gyro.whoami, "odr_hz": info.gyro.odr_hz,
                 "fs_dps": info.gyro.fs_dps, "lsb_per_dps": info.gyro.lsb_per_dps} if info.has_gyro else None,
        "mag": {"addr": info.mag.addr, "id": info.mag.id, "odr_hz": info.mag.odr_chz / 100,
                "fs_mgauss": info.mag.fs_mgauss, "lsb_per_gauss_xy": info.mag.lsb_per_gauss_xy,
                "lsb_per_gauss_z": info.mag.lsb_per_gauss_z} if info.has_mag else None,
    }


def describe_device(info: InfoFrame) -> str:
    """One line for people: the firmware and each sensor found, or NOT FOUND."""
    parts = [f"firmware {'.'.join(map(str, info.fw_version))}, {info.sample_rate_hz} Hz"]
    parts.append(f"accel 0x{info.accel.addr:02x}" if info.has_accel else "accel NOT FOUND")
    parts.append(f"gyro 0x{info.gyro.addr:02x} (WHO_AM_I 0x{info.gyro.whoami:02x})" if info.has_gyro
                 else "gyro NOT FOUND")
    parts.append(f"mag 0x{info.mag.addr:02x}" if info.has_mag else "mag NOT FOUND")
    return ", ".join(parts)


def delimited_pieces(data: bytes) -> list[bytes]:
    """A read split after each 0x00 (the serial protocol's frame delimiter; text formats have none), so
    what one frame changes (an INFO) is seen before the frames after it are decoded."""
    if b"\x00" not in data[:-1]:
        return [data]
    parts = data.split(b"\x00")
    pieces = [part + b"\x00" for part in parts[:-1]]
    return pieces + [parts[-1]] if parts[-1] else pieces


class SerialSource(Source):
    kind = "serial"
    byte_stream = True

    def __init__(self, url: str, baud: int = 115200, spec: str = "", description: str = "",
                 raw_capture: BinaryIO | None = None, port_lookup: PortLookup | None = None) -> None:
        if isinstance(baud, bool) or not isinstance(baud, int) or not 1 <= baud <= MAX_BAUD:
            raise SourceError(f"serial: the baud rate must be a whole number from 1 to {MAX_BAUD}, got {baud!r}")
        self.url = url
        self.baud = baud
        self.spec = spec or f"serial:{url}@{baud}"
        self.description = description or f"serial port {url} at {baud} baud"
        self.decoder = AutoDecoder()
        self.raw_capture = raw_capture
        self.bytes_read = 0
        self.reconnects = 0
        self.dropped_events = 0
        self.device_link = DeviceLink()
        try:
            self._port: serial.SerialBase | None = open_port(url, baud)
        except (serial.SerialException, OSError, ValueError, OverflowError) as exc:
            raise SourceError(f"serial: cannot open {url}: {why_not_opened(url, exc)}") from None
        # the board's USB identity, read once the port is open (port_lookup: injectable, as for tests' ptys)
        listed = (port_lookup or port_info)(url)
        self.usb_device_id = usb_device_id(listed)
        self._board_name = board_name(listed)  # what a person calls it (`Arduino Uno`), None: the OS says not
        self._port_lookup = port_lookup
        self._board_now = self.usb_device_id  # read again after each replug: another board may be there
        self._reader_stop: threading.Event | None = None  # set while a reader thread runs

    @classmethod
    def from_spec(cls, rest: str, spec: str) -> SerialSource:
        """`serial:PATH_OR_URL[@BAUD]`, 115200 baud by default."""
        path, baud = split_at(rest)
        if not path:
            raise SourceError(f"--source {spec!r}: give a port, e.g. serial:/dev/ttyACM0@115200")
        return cls(path, baud_of_spec(baud, spec), spec=spec)

    def device_name(self) -> str:
        """The board's USB identity when the port has a serial number (`usb-2341-0043-SERIAL`: the same
        board on another port keeps its calibration, another board on this port gets none of it), else
        the port's name (`ttyACM0`, `COM3`, `cu.usbmodem1101`, a by-id link's name; a pty has no USB)."""
        return self.usb_device_id or self.port_name()

    def board_identity(self) -> str | None:
        """The USB identity of the board on the port now (after a replug: the one plugged in)."""
        return self._board_now

    def board_name(self) -> str | None:
        """The board's name as the OS gives it (`Arduino Uno`), while the board opened is on the port."""
        return self._board_name if self._board_now == self.usb_device_id else None

    def former_device_names(self) -> list[str]:
        """The port's name, under which this board's calibration was saved before boards were known
        by their USB identity (gateway/calibration/store.py `adopt` moves such a file to the board)."""
        return [self.port_name()] if self.usb_device_id else []

    def port_name(self) -> str:
        if "://" in self.url:
            return Path(self.url).name or self.kind
        return re.split(r"[\\/]", self.url)[-1] or self.kind  # (also `\\.\COM12`, `C:\dir\port`)

    def close(self) -> None:
        """Releases the port: closes it if no reader took it yet, else stops the reader, which closes
        it within one read timeout. Safe to call more than once."""
        port, self._port = self._port, None
        if port is not None:
            port.close()
        if self._reader_stop is not None:
            self._reader_stop.set()

    @property
    def sends_fused_quaternions(self) -> bool | None:
        return self.decoder.sends_fused_quaternions

    @property
    def detected_format(self) -> str | None:
        return self.decoder.format

    def set_euler_order(self, euler_order: str) -> None:
        self.decoder.set_euler_order(euler_order)

    def stats(self) -> dict:
        return {"format": self.decoder.format, "bytes_read": self.bytes_read, "reconnects": self.reconnects,
                "dropped_events": self.dropped_events, "device": device_summary(self._device_info()),
                **self.decoder.stats()}

    def _device_info(self):
        inner = self.decoder.decoder
        return inner.info if isinstance(inner, SerialProtocolDecoder) else None

    def device_info(self) -> InfoFrame | None:
        """The board's latest INFO (None before one, or for a board that speaks another format)."""
        return self._device_info()

    def _configure(self, port, state: str, emit) -> None:
        """One turn of the board's configuration: the next command (or a retry) and its outcome."""
        inner = self.decoder.decoder
        link = self.device_link
        if not isinstance(inner, SerialProtocolDecoder):
            if self.decoder.format is not None and not self._other_format_said and link.busy:
                self._other_format_said = True
                emit(SourceStatus(state, f"device: the board speaks {self.decoder.format}, not protocol v1: "
                                         "its rate and full scales cannot be set from here"))
            return
        acks = list(inner.converter.acks)
        inner.converter.acks.clear()
        data, notes = link.step(time.monotonic(), inner.info, acks)
        if data:
            port.write(data)
        for note in notes:
            emit(SourceStatus(state, note))

    async def events(self) -> AsyncIterator[SourceEvent]:
        loop = asyncio.get_running_loop()
        queue: asyncio.Queue[SourceEvent] = asyncio.Queue()
        stop = threading.Event()
        self._reader_stop = stop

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
        self._announced_info = None
        self._announced_fused = self.sends_fused_quaternions
        self._other_format_said = False
        backoff = BACKOFF_START_S
        while not stop.is_set():
            if port is None:
                try:
                    port = open_port(self.url, self.baud)
                except (serial.SerialException, OSError, ValueError):  # (a replugged device may refuse the baud)
                    stop.wait(backoff)
                    backoff = min(BACKOFF_MAX_S, backoff * 2)
                    continue
                backoff = BACKOFF_START_S
                self._board_now = lookup_device_id(self.url, self._port_lookup)
                self.reconnects += 1
                self.device_link.on_reconnect()
            emit(SourceStatus(state, self.description))
            try:  # (pyserial's open() already flushed the input; the decoder resyncs on its own)
                while not stop.is_set():
                    data = port.read(max(1, port.in_waiting))
                    if not data:
                        self._configure(port, state, emit)  # a stopped board sends nothing: retries go on
                        continue
                    self.bytes_read += len(data)
                    if self.raw_capture is not None:
                        self._capture(data)
                    self._decode(data, time.monotonic() - t0, port, state, emit)
                    reply = self.decoder.data_to_send()
                    if reply:
                        port.write(reply)
                    self._configure(port, state, emit)
            except (serial.SerialException, OSError) as exc:
                emit(SourceStatus("lost", f"{self.url}: {exc}"))
                state = "reconnected"
            finally:
                port.close()
                port = None

    def _decode(self, data: bytes, t_s: float, port, state: str, emit) -> None:
        """One read's events in the order their bytes came: a format learnt from them before its first
        samples, a new INFO's statuses before the samples that followed it (the read is decoded a
        serial protocol frame at a time)."""
        for piece in delimited_pieces(data):
            info = self._device_info()
            samples = self.decoder.feed(piece, t_s=t_s)
            if self.sends_fused_quaternions != self._announced_fused:
                self._announced_fused = self.sends_fused_quaternions
                emit(SourceFormat(self._announced_fused))
            for sample in samples:
                emit(sample)
            if self._device_info() is info:
                continue
            info = self._device_info()
            if info is not None and info != self._announced_info:
                self._announced_info = info  # the board said what it has: tell viewers, with what is missing
                emit(SourceStatus("connected" if state == "connected" else "reconnected", describe_device(info)))
            self._configure(port, state, emit)

    def _capture(self, data: bytes) -> None:
        try:
            self.raw_capture.write(data)
            self.raw_capture.flush()
        except OSError as exc:  # disk full: stop capturing, keep streaming, keep what was written
            print(f"imuscope: raw capture stopped: {exc}", flush=True)
            self.raw_capture = None
