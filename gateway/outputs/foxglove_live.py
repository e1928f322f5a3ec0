"""`--foxglove [HOST:]PORT`: the live stream over the Foxglove WebSocket protocol
(`foxglove.websocket.v1`, served by the foxglove-sdk), for Foxglove and Lichtblick.

Channels as in a `.mcap` recording (gateway/outputs/mcap_recording.py): `/imu` sensor_msgs/msg/Imu and `/mag`
sensor_msgs/msg/MagneticField (CDR, ROS 2 schemas), `/tf` foxglove.FrameTransform world -> board
(protobuf), `/imuscope` JSON (per sample seq, t, rx, health; `config` and `status` messages). The
values are the ones the gateway's /ws viewers get (calibrated, tared, rounded as on the wire).

The hub calls `FoxgloveLive.tap` with every message it publishes, on the event loop thread; a
message for a channel nobody subscribed to is not even encoded, and the sdk queues the others per
client (a bounded backlog, the oldest dropped), so the tap never blocks.

Access: the sdk's server checks no token and no Origin, so it binds loopback by default and
`--share` is refused unless `--foxglove` names a loopback address (`check_share`); with `--share`
others reach it through the gateway's own port at `/foxglove?token=...`, where the gateway's access
rules apply (gateway/outputs/foxglove_relay.py).
"""

from __future__ import annotations

import argparse
import ipaddress
from typing import Any

from ..option_types import PORT_NUMBER
from ..stream_feature import StreamFeature

from .mcap_recording import (IMU_MSGDEF, IMU_TYPE, INFO_SCHEMA, INFO_SCHEMA_NAME, MAG_MSGDEF,
                             MAG_TYPE, TOPIC_IMU, TOPIC_INFO, TOPIC_MAG, TOPIC_TF, frame_transform,
                             frame_transform_schema, imu_message, info_sample, mag_message, ros2_encoder)
from ..errors import RuntimeFailure

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
BACKLOG_MESSAGES = 1024  # per client, in the sdk; beyond it the oldest data message is dropped


class FoxgloveError(RuntimeFailure, RuntimeError):
    """The Foxglove server cannot start (port in use...); the message is one line."""


def listen_address(text: str) -> tuple[str, int]:
    """`PORT`, `HOST:PORT` or `[IPV6]:PORT` -> (host, port); argparse type."""
    host, sep, port_text = text.rpartition(":")
    if not sep:
        host = DEFAULT_HOST
    host = host.strip("[]") or DEFAULT_HOST
    try:
        int(port_text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"give [HOST:]PORT, e.g. 8765 or 127.0.0.1:8765; got {text!r}") from None
    return host, PORT_NUMBER(port_text)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--foxglove", metavar="[HOST:]PORT", type=listen_address, default=None,
                        help="also serve the stream over the Foxglove WebSocket protocol (Foxglove, Lichtblick: "
                             f"open ws://HOST:PORT); HOST defaults to {DEFAULT_HOST}. It checks no token: with "
                             "--share it must stay on loopback")


def is_loopback_host(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_share(address: tuple[str, int] | None, share: bool) -> str | None:
    """The one-line error for `--foxglove` with `--share` off loopback, else None."""
    if address is None or not share or is_loopback_host(address[0]):
        return None
    return (f"--foxglove {address[0]}:{address[1]}: the Foxglove server checks no token, so with --share it "
            "stays on loopback (give a port alone, or 127.0.0.1:PORT); others reach it through the gateway's "
            "port at /foxglove?token=...")


class FoxgloveLive:
    """A Foxglove WebSocket server fed with the hub's messages: `start()`, hub.taps.append(live.tap),
    `stop()`. On a stream: `FoxgloveOutput`."""

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, name: str = "imuscope") -> None:
        self.host, self.requested_port, self.name = host, port, name
        self.messages_logged = 0
        self._server = None
        self._context = None
        self._channels: dict[str, Any] = {}
        self._encode_imu = ros2_encoder(IMU_TYPE, IMU_MSGDEF)
        self._encode_mag = ros2_encoder(MAG_TYPE, MAG_MSGDEF)

    @property
    def port(self) -> int | None:
        return None if self._server is None else self._server.port

    def start(self) -> int:
        """Binds and serves; returns the port. Raises FoxgloveError (one line)."""
        import foxglove
        context = self._context = foxglove.Context()  # kept: channels vanish with their context
        self._channels = _make_channels(context)
        try:
            self._server = foxglove.start_server(name=self.name, host=self.host, port=self.requested_port,
                                                 context=context, capabilities=[],
                                                 message_backlog_size=BACKLOG_MESSAGES)
        except Exception as exc:  # noqa: BLE001 - the sdk raises its own error types
            raise FoxgloveError(f"cannot serve Foxglove on {self.host}:{self.requested_port}: {exc}") from None
        return self._server.port

    def stop(self) -> None:
        server, self._server = self._server, None
        if server is not None:
            server.stop()
        for channel in self._channels.values():
            channel.close()
        self._channels = {}
        self._context = None

    def tap(self, message: dict[str, Any]) -> None:
        """A hub tap: every message the hub publishes (event loop thread; never blocks)."""
        if self._server is None:
            return
        kind = message.get("type")
        if kind == "sample":
            self._log_sample(message)
        elif kind == "samples":
            for sample in message.get("samples", ()):
                self._log_sample(sample)
        elif kind in ("config", "status"):
            self._log(TOPIC_INFO, None, lambda: message)

    def _log_sample(self, m: dict[str, Any]) -> None:
        t = m["t"]
        log_time = round(m["rx"] * 1e9) if m.get("rx") is not None else None
        q = m.get("q")
        wxyz = None if q is None else (q["w"], q["x"], q["y"], q["z"])
        self._log(TOPIC_IMU, log_time, lambda: self._encode_imu(
            imu_message(t, m.get("accel_mps2"), m.get("gyro_radps"), wxyz)))
        if m.get("mag_uT") is not None:
            self._log(TOPIC_MAG, log_time, lambda: self._encode_mag(mag_message(t, m["mag_uT"])))
        if wxyz is not None:
            self._log(TOPIC_TF, log_time, lambda: frame_transform(t, wxyz).encode())
        self._log(TOPIC_INFO, log_time, lambda: info_sample(m["seq"], t, m.get("rx"), m.get("health")))

    def _log(self, topic: str, log_time: int | None, build) -> None:
        channel = self._channels.get(topic)
        if channel is None or not channel.has_sinks():
            return  # nobody subscribed: nothing to encode
        channel.log(build(), log_time=log_time)
        self.messages_logged += 1


class FoxgloveOutput(StreamFeature):
    """--foxglove on a stream: the Foxglove server starts once the gateway's port is bound (a
    FoxgloveError if it cannot listen) and is fed the stream's hub; the port's /foxglove relays to
    it (`port`)."""

    name = "foxglove"

    def __init__(self, stream, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT) -> None:
        self.stream = stream
        self.live = FoxgloveLive(host, port)

    @property
    def port(self) -> int | None:
        return self.live.port

    def open(self) -> None:
        self.live.start()
        self.stream.hub.taps.append(self.live.tap)

    def close(self) -> None:
        if self.live.tap in self.stream.hub.taps:
            self.stream.hub.taps.remove(self.live.tap)
        self.live.stop()


def _make_channels(context) -> dict[str, Any]:
    from foxglove import Channel, Schema
    tf = frame_transform_schema()
    return {
        TOPIC_IMU: Channel(TOPIC_IMU, message_encoding="cdr", context=context,
                           schema=Schema(name=IMU_TYPE, encoding="ros2msg", data=IMU_MSGDEF.encode())),
        TOPIC_MAG: Channel(TOPIC_MAG, message_encoding="cdr", context=context,
                           schema=Schema(name=MAG_TYPE, encoding="ros2msg", data=MAG_MSGDEF.encode())),
        TOPIC_TF: Channel(TOPIC_TF, message_encoding=tf.encoding, context=context,
                          schema=Schema(name=tf.name, encoding=tf.encoding, data=tf.data)),
        TOPIC_INFO: Channel(TOPIC_INFO, message_encoding="json", context=context,
                            schema=Schema(name=INFO_SCHEMA_NAME, encoding="jsonschema",
                                          data=_schema_bytes(INFO_SCHEMA))),
    }


def _schema_bytes(schema: dict[str, Any]) -> bytes:
    import json
    return json.dumps(schema, separators=(",", ":")).encode()
