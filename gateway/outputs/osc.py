"""`--osc [HOST:]PORT`: every stream's orientation and sensors as Open Sound Control (python-osc),
for Max, Pure Data, TouchDesigner, SuperCollider.

For each sample due at `--osc-rate` (decimated by sensor time, as a viewer's `?rate=`), one bundle
whose time tag is the sample's receive time (`rx`, wall clock), holding float32 messages:
  /imuscope/STREAM/quaternion w x y z
  /imuscope/STREAM/euler      roll pitch yaw   (degrees)
  /imuscope/STREAM/accel      x y z            (m/s^2)
  /imuscope/STREAM/gyro       x y z            (rad/s)
  /imuscope/STREAM/mag        x y z            (uT; left out when the sample has none)
The values are those the gateway's /ws viewers get.

UDP by default (one datagram per bundle); `--osc-tcp`: OSC 1.1 over TCP, SLIP-framed, with a
reconnect on loss. Packets go only to the address given on the command line (default host
127.0.0.1); nothing is received. The tap never blocks: a datagram the kernel will not take now, or a
TCP peer more than WRITE_BUFFER_CAP bytes behind, costs that bundle (`dropped`); so does a TCP peer
not connected (`offline`).
"""

from __future__ import annotations

import argparse
import asyncio
import socket
import time
from typing import Any

from pythonosc import slip
from pythonosc.osc_bundle_builder import OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder

from ..serve.hub import Decimator
from ..stream_feature import StreamFeature

DEFAULT_HOST = "127.0.0.1"
DEFAULT_RATE_HZ = 60.0
WRITE_BUFFER_CAP = 256 * 1024
BACKOFF_MIN_S, BACKOFF_MAX_S = 0.5, 10.0
PREFIX = "/imuscope"


def destination(text: str) -> tuple[str, int]:
    """`PORT`, `HOST:PORT` or `[IPV6]:PORT` -> (host, port); argparse type."""
    host, sep, port_text = text.rpartition(":")
    host = host.strip("[]") if sep else DEFAULT_HOST
    try:
        port = int(port_text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"give [HOST:]PORT, e.g. 9000 or 127.0.0.1:9000; got {text!r}") from None
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"port must be 1..65535, got {port}")
    if not host:
        raise argparse.ArgumentTypeError(f"no host in {text!r}: give HOST:PORT or PORT alone (127.0.0.1)")
    return host, port


def _rate(text: str) -> float:
    try:
        rate = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a rate in Hz: {text!r}") from None
    if not 0.1 <= rate <= 1000:
        raise argparse.ArgumentTypeError(f"--osc-rate must be 0.1..1000 Hz, got {text}")
    return rate


def add_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("OSC (Max, Pure Data, TouchDesigner...)")
    group.add_argument("--osc", type=destination, metavar="[HOST:]PORT", default=None,
                       help="send /imuscope/STREAM/quaternion, /euler (deg), /accel, /gyro, /mag to this address "
                            f"(HOST defaults to {DEFAULT_HOST}; nothing else is sent anywhere)")
    group.add_argument("--osc-rate", type=_rate, default=DEFAULT_RATE_HZ, metavar="HZ",
                       help=f"bundles per second, by sensor time (default: {DEFAULT_RATE_HZ:g})")
    group.add_argument("--osc-tcp", action="store_true", help="OSC 1.1 over TCP (SLIP framing) instead of UDP")


def check_arguments(args: argparse.Namespace, parser) -> None:
    if args.osc is None and (args.osc_tcp or args.osc_rate != DEFAULT_RATE_HZ):
        parser.error("--osc-rate / --osc-tcp need --osc [HOST:]PORT")


def _message(address: str, values) -> Any:
    builder = OscMessageBuilder(address)
    for value in values:
        builder.add_arg(float(value), OscMessageBuilder.ARG_TYPE_FLOAT)
    return builder.build()


def bundle_for(base: str, m: dict[str, Any]) -> bytes:
    """One sample's OSC bundle (bytes), time-tagged with its receive time."""
    builder = OscBundleBuilder(m.get("rx") or time.time())
    q, e = m["q"], m["euler_deg"]
    builder.add_content(_message(f"{base}/quaternion", (q["w"], q["x"], q["y"], q["z"])))
    builder.add_content(_message(f"{base}/euler", (e["roll"], e["pitch"], e["yaw"])))
    for key, name in (("accel_mps2", "accel"), ("gyro_radps", "gyro"), ("mag_uT", "mag")):
        if m.get(key) is not None:
            builder.add_content(_message(f"{base}/{name}", m[key]))
    return builder.build().dgram


class OscOutput(StreamFeature):
    """One stream to one OSC destination: `start()` (in the running loop) puts `tap` on the hub. A
    stream feature (gateway/stream_feature.py): /healthz shows `snapshot()` under "osc", the link
    counters its state."""

    name = "osc"

    def __init__(self, gateway, host: str, port: int, rate_hz: float = DEFAULT_RATE_HZ, tcp: bool = False) -> None:
        self.gateway = gateway
        self.host, self.port, self.rate_hz, self.tcp = host, port, rate_hz, tcp
        self.base = f"{PREFIX}/{gateway.name}"
        self.state = "starting"  # UDP: sending | failed; TCP: connecting | connected | reconnecting; stopped
        self.last_error: str | None = None
        self.counts = {"bundles": 0, "dropped": 0, "offline": 0, "send_errors": 0, "connects": 0}
        self._decimator = Decimator(rate_hz)
        self._sock: socket.socket | None = None
        self._address = None
        self._writer: asyncio.StreamWriter | None = None
        self._task: asyncio.Task | None = None

    def start(self) -> None:
        """UDP: resolves the address now (OSError: one line); TCP: connects in a task, retrying."""
        if self.tcp:
            self.state = "connecting"
            self._task = asyncio.get_running_loop().create_task(self._connect_loop(), name=f"osc {self.base}")
        else:
            family, kind, proto, _, address = socket.getaddrinfo(self.host, self.port, type=socket.SOCK_DGRAM)[0]
            self._sock = socket.socket(family, kind, proto)
            self._sock.setblocking(False)
            self._address = address
            self.state = "sending"
        self.gateway.hub.taps.append(self.tap)

    def stop(self) -> None:
        if self.tap in self.gateway.hub.taps:
            self.gateway.hub.taps.remove(self.tap)
        if self._task is not None:
            self._task.cancel()
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._sock is not None:
            self._sock.close()
            self._sock = None
        self.state = "stopped"

    async def _connect_loop(self) -> None:
        backoff = BACKOFF_MIN_S
        while True:
            try:
                _, writer = await asyncio.open_connection(self.host, self.port)
            except OSError as exc:
                self.last_error = f"cannot connect to {self.host}:{self.port}: {exc.strerror or exc}"
                self.state = "reconnecting"
                await asyncio.sleep(backoff)
                backoff = min(BACKOFF_MAX_S, backoff * 2)
                continue
            backoff = BACKOFF_MIN_S
            self._writer = writer
            self.counts["connects"] += 1
            self.state = "connected"
            try:
                await writer.wait_closed()  # we never read: the peer closing ends it
            except OSError as exc:
                self.last_error = f"connection lost: {exc.strerror or exc}"
            self._writer = None
            self.state = "reconnecting"

    def tap(self, message: dict[str, Any]) -> None:
        kind = message.get("type")
        if kind == "sample":
            self._maybe_send(message)
        elif kind == "samples":
            for sample in message.get("samples", ()):
                self._maybe_send(sample)

    def _maybe_send(self, m: dict[str, Any]) -> None:
        if not self._decimator.due(m["t"]):
            return
        if self.tcp:
            writer = self._writer
            if writer is None or writer.is_closing():
                self.counts["offline"] += 1  # not connected (yet, or again): the bundle is not kept
                return
            if writer.transport.get_write_buffer_size() > WRITE_BUFFER_CAP:
                self.counts["dropped"] += 1  # the peer reads too slowly
                return
            writer.write(slip.encode(bundle_for(self.base, m)))
        else:
            if self._sock is None:
                return
            try:
                self._sock.sendto(bundle_for(self.base, m), self._address)
            except BlockingIOError:
                self.counts["dropped"] += 1
                return
            except OSError as exc:  # e.g. ECONNREFUSED reported for an earlier datagram: nobody listens
                self.counts["send_errors"] += 1
                self.last_error = exc.strerror or str(exc)
                return
        self.counts["bundles"] += 1

    def open(self) -> None:
        self.start()

    def close(self) -> None:
        self.stop()

    def health(self) -> dict[str, Any]:
        return {"osc": self.snapshot()}

    def link_stats(self) -> dict[str, Any]:
        return {"osc": self.state}

    def snapshot(self) -> dict[str, Any]:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return {"to": f"{'tcp' if self.tcp else 'udp'}://{host}:{self.port}", "addresses": f"{self.base}/*",
                "state": self.state, "rate_hz": self.rate_hz, "last_error": self.last_error, **self.counts}


def start_outputs(address: tuple[str, int], rate_hz: float, tcp: bool, gateways) -> list[OscOutput]:
    """One sender per stream, started; OSError (the host does not resolve...) leaves none running."""
    outputs = [gateway.add_feature(OscOutput(gateway, *address, rate_hz=rate_hz, tcp=tcp)) for gateway in gateways]
    try:
        for output in outputs:
            output.start()
    except OSError:
        stop_outputs(outputs)
        raise
    return outputs


def stop_outputs(outputs: list[OscOutput]) -> None:
    for output in outputs:
        output.stop()
        output.gateway.remove_feature(output)
