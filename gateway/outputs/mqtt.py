"""Publishes every stream to an MQTT broker (`--mqtt mqtt://HOST:PORT/PREFIX`), for many viewers.

Topics, for each stream (`PREFIX/STREAM/...`):
- `hello`   retained, QoS 1: what a viewer needs to start (the gateway's viewer hello: names, not paths);
            published again whenever the source state or the configuration changes.
- `status`  retained, QoS 1: `{"state":"online",...}`; the last will and a clean stop say `"offline"`.
- `q`       QoS 0: compact orientation `{"seq","t","rx","q":{"w","x","y","z"}}` at `--mqtt-rate` Hz.
- `samples` QoS 0: every full sample message, batched: `{"type":"samples","samples":[...]}` each 100 ms.
- `stats`   QoS 0: the gateway's once-a-second `stats` message, as viewers of `/ws` get it.

Nothing is subscribed from the broker. The hub calls `StreamPublisher.tap` with every message it
publishes, on the event loop thread; the tap only appends to a bounded outbox (full: the oldest
message goes, counted). A task on the loop hands the outbox to paho, at most INFLIGHT_LIMIT messages
not yet written to the socket at a time, so a slow broker never grows memory. paho's own network
thread connects, writes, and reconnects with back-off when the broker goes away; the gateway's own
viewers are served meanwhile. `snapshot()` says how the link is, for `/healthz`.

Credentials never come from the command line: `--mqtt-password-file` (one line `USER:PASSWORD`, the
format `mosquitto_passwd -U` reads) or IMUSCOPE_MQTT_USER / IMUSCOPE_MQTT_PASSWORD.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import secrets
import ssl
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import paho.mqtt.client as paho

from .. import __version__
from ..option_types import number_in
from ..serve import wire
from ..small_files import read_small_text
from ..serve.hub import Decimator
from ..serve.wire import compact_sample
from ..stream_feature import StreamFeature
from ..errors import UsageError

DEFAULT_RATE_HZ = 30.0
DEFAULT_PREFIX = "imuscope"
SAMPLES_BATCH_S = 0.1
OUTBOX_LIMIT = 1024  # messages waiting for the broker; beyond it the oldest is dropped
INFLIGHT_LIMIT = 64  # QoS 0 messages handed to paho but not yet written to the socket
QUEUED_QOS1_LIMIT = 16  # retained hello/status waiting for a PUBACK (paho's own queue)
KEEPALIVE_S = 15
BACKOFF_MIN_S, BACKOFF_MAX_S = 0.5, 30.0
STOP_TIMEOUT_S = 2.0  # a clean stop waits this long for the "offline" status to go out
ENV_USER, ENV_PASSWORD = "IMUSCOPE_MQTT_USER", "IMUSCOPE_MQTT_PASSWORD"
_TOPIC_LEVEL_FORBIDDEN = set("+#\x00")


@dataclass(frozen=True)
class MqttSettings:
    """Where and how to publish; `url` is what may be shown (it never holds credentials)."""
    host: str
    port: int
    prefix: str
    tls: bool = False
    ca_file: Path | None = None
    cert_file: Path | None = None
    key_file: Path | None = None
    user: str | None = None
    password: str | None = field(default=None, repr=False)
    rate_hz: float = DEFAULT_RATE_HZ
    backoff_min_s: float = BACKOFF_MIN_S
    backoff_max_s: float = BACKOFF_MAX_S

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{'mqtts' if self.tls else 'mqtt'}://{host}:{self.port}/{self.prefix}"


class MqttUrlError(UsageError, ValueError):
    """A --mqtt URL that cannot be used; the message says why in one line."""


def parse_mqtt_url(text: str) -> tuple[str, int, str, bool]:
    """`mqtt://HOST[:PORT]/PREFIX` or `mqtts://...` -> (host, port, prefix, tls)."""
    try:
        parts = urlsplit(text)
        port = parts.port
    except ValueError as exc:
        raise MqttUrlError(f"{text!r}: {exc}") from None
    if parts.scheme not in ("mqtt", "mqtts"):
        raise MqttUrlError(f"{text!r}: give mqtt://HOST:PORT/PREFIX or mqtts://HOST:PORT/PREFIX")
    if parts.username is not None or parts.password is not None:
        raise MqttUrlError("no user or password in the URL (it shows in the process list): use "
                           f"--mqtt-password-file or {ENV_USER} / {ENV_PASSWORD}")
    if not parts.hostname:
        raise MqttUrlError(f"{text!r}: no broker host")
    if parts.query or parts.fragment:
        raise MqttUrlError(f"{text!r}: no query or fragment, only mqtt://HOST:PORT/PREFIX")
    prefix = parts.path.strip("/") or DEFAULT_PREFIX
    levels = prefix.split("/")
    if any(not level or _TOPIC_LEVEL_FORBIDDEN & set(level) for level in levels) or prefix.startswith("$"):
        raise MqttUrlError(f"{text!r}: the topic prefix {prefix!r} must be plain topic levels (no +, #, $, "
                           "empty levels)")
    tls = parts.scheme == "mqtts"
    return parts.hostname, port or (8883 if tls else 1883), prefix, tls


def _url_argument(text: str) -> str:
    try:
        parse_mqtt_url(text)
    except MqttUrlError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


_rate_argument = number_in(0.1, 1000, "a rate", unit=" Hz")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds --mqtt URL and its options to the gateway's parser."""
    group = parser.add_argument_group("MQTT (publish every stream to an existing broker)")
    group.add_argument("--mqtt", type=_url_argument, metavar="URL",
                       help="publish to this broker: mqtt://HOST:PORT/PREFIX or mqtts://... (topics "
                            "PREFIX/STREAM/hello, status, q, samples, stats)")
    group.add_argument("--mqtt-rate", type=_rate_argument, default=DEFAULT_RATE_HZ, metavar="HZ",
                       help=f"rate of the compact orientation topic PREFIX/STREAM/q (default: {DEFAULT_RATE_HZ:g})")
    group.add_argument("--mqtt-ca", type=Path, metavar="FILE", help="mqtts: CA certificates to trust (PEM)")
    group.add_argument("--mqtt-cert", type=Path, metavar="FILE", help="mqtts: client certificate (PEM)")
    group.add_argument("--mqtt-key", type=Path, metavar="FILE", help="mqtts: the private key of --mqtt-cert")
    group.add_argument("--mqtt-password-file", type=Path, metavar="FILE",
                       help=f"a file with one line USER:PASSWORD (else {ENV_USER} / {ENV_PASSWORD})")


def read_credentials(path: Path | None, environ: dict[str, str]) -> tuple[str | None, str | None]:
    """(user, password) from `USER:PASSWORD` in the file, else from the environment; ValueError if unusable."""
    if path is None:
        user, password = environ.get(ENV_USER) or None, environ.get(ENV_PASSWORD) or None
        if password is not None and user is None:
            raise ValueError(f"{ENV_PASSWORD} is set but {ENV_USER} is not")
        return user, password
    try:
        text = read_small_text(path)
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"--mqtt-password-file {path}: {getattr(exc, 'strerror', None) or exc}") from None
    line = next((raw.strip() for raw in text.splitlines() if raw.strip()), "")
    user, colon, password = line.partition(":")
    if not colon or not user:
        raise ValueError(f"--mqtt-password-file {path}: expected one line USER:PASSWORD")
    return user, password


def settings_from_args(args: argparse.Namespace, parser: argparse.ArgumentParser,
                       environ: dict[str, str] | None = None) -> MqttSettings | None:
    """The checked settings (None without --mqtt); a bad combination is `parser.error` (one line, exit 2)."""
    tls_files = {"--mqtt-ca": args.mqtt_ca, "--mqtt-cert": args.mqtt_cert, "--mqtt-key": args.mqtt_key}
    if args.mqtt is None:
        given = [name for name, value in {**tls_files, "--mqtt-password-file": args.mqtt_password_file}.items()
                 if value is not None]
        if given:
            parser.error(f"{given[0]} needs --mqtt URL")
        return None
    host, port, prefix, tls = parse_mqtt_url(args.mqtt)
    if not tls and any(value is not None for value in tls_files.values()):
        parser.error("--mqtt-ca / --mqtt-cert / --mqtt-key need an mqtts:// URL")
    if (args.mqtt_cert is None) != (args.mqtt_key is None):
        parser.error("--mqtt-cert and --mqtt-key go together")
    for name, path in tls_files.items():
        if path is not None and not path.is_file():
            parser.error(f"{name} {path}: no such file")
    try:
        user, password = read_credentials(args.mqtt_password_file, os.environ if environ is None else environ)
    except ValueError as exc:
        parser.error(str(exc))
    settings = MqttSettings(host, port, prefix, tls, args.mqtt_ca, args.mqtt_cert, args.mqtt_key, user, password,
                            args.mqtt_rate)
    if tls:
        try:
            tls_context(settings)
        except (OSError, ssl.SSLError) as exc:
            parser.error(f"--mqtt-ca / --mqtt-cert / --mqtt-key: cannot load them: {exc}")
    return settings


def tls_context(settings: MqttSettings) -> ssl.SSLContext:
    """The client TLS context: the system's CAs or --mqtt-ca, and the client certificate if given."""
    context = ssl.create_default_context(cafile=str(settings.ca_file) if settings.ca_file else None)
    if settings.cert_file is not None:
        context.load_cert_chain(settings.cert_file, settings.key_file)
    return context


@dataclass
class _Outgoing:
    topic: str
    payload: bytes
    qos: int = 0
    retain: bool = False


class StreamPublisher(StreamFeature):
    """One stream to one broker connection, with its own last will; a stream feature
    (gateway/stream_feature.py): /healthz shows `snapshot()` under "mqtt", the link counters the
    broker's state."""

    name = "mqtt"

    def __init__(self, gateway, settings: MqttSettings, client_id: str | None = None) -> None:
        self.gateway = gateway
        self.settings = settings
        self.base = f"{settings.prefix}/{gateway.name}"
        self.state = "starting"  # starting | connecting | connected | reconnecting | stopped
        self.counts = {"published": 0, "dropped_queue_full": 0, "dropped_offline": 0, "connects": 0,
                       "disconnects": 0, "connect_failures": 0}
        self.last_error: str | None = None
        self.since = time.time()
        self._outbox: deque[_Outgoing] = deque()
        self._inflight: deque[paho.MQTTMessageInfo] = deque()
        self._batch: list[dict[str, Any]] = []
        self._q = Decimator(settings.rate_hz)
        self._lock = threading.Lock()  # state and counters: written by paho's thread too
        self._wake: asyncio.Event | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._task: asyncio.Task | None = None
        self.client = self._make_client(client_id or f"imuscope-{gateway.name}-{secrets.token_hex(4)}")

    # -- set-up ---------------------------------------------------------------------------
    def _make_client(self, client_id: str) -> paho.Client:
        client = paho.Client(paho.CallbackAPIVersion.VERSION2, client_id=client_id, protocol=paho.MQTTv311,
                             clean_session=True)
        if self.settings.user is not None:
            client.username_pw_set(self.settings.user, self.settings.password)
        if self.settings.tls:
            client.tls_set_context(tls_context(self.settings))
        client.will_set(f"{self.base}/status", self._status_payload("offline", "connection lost"), qos=1, retain=True)
        client.reconnect_delay_set(self.settings.backoff_min_s, self.settings.backoff_max_s)
        client.max_queued_messages_set(QUEUED_QOS1_LIMIT)
        client.on_connect = self._on_connect
        client.on_disconnect = self._on_disconnect
        client.on_connect_fail = self._on_connect_fail
        client.connect_timeout = 3.0  # a broker that does not answer: paho's thread retries (back-off)
        return client

    def start(self) -> None:
        """Connects in paho's thread (retrying with back-off) and starts handing messages over; needs a
        running event loop. Registers the tap on the stream's hub."""
        self._loop = asyncio.get_running_loop()
        self._wake = asyncio.Event()
        self._set_state("connecting")
        self.client.connect_async(self.settings.host, self.settings.port, keepalive=KEEPALIVE_S)
        self.client.loop_start()
        self.gateway.hub.taps.append(self.tap)
        self._task = self._loop.create_task(self._run(), name=f"mqtt {self.base}")

    def stop(self) -> None:
        """Says "offline" (retained), disconnects and ends paho's thread; waits at most STOP_TIMEOUT_S."""
        was_connected = self.client.is_connected()
        self._set_state("stopped")
        if self.tap in self.gateway.hub.taps:
            self.gateway.hub.taps.remove(self.tap)
        if self._task is not None:
            self._task.cancel()
        if was_connected:
            info = self.client.publish(f"{self.base}/status", self._status_payload("offline", "gateway stopped"),
                                       qos=1, retain=True)
            if info.rc == paho.MQTT_ERR_SUCCESS:
                try:
                    info.wait_for_publish(STOP_TIMEOUT_S)
                except (RuntimeError, ValueError):
                    pass
        self.client.disconnect()
        self.client.loop_stop()

    # -- paho's thread ----------------------------------------------------------------------
    def _on_connect(self, client, userdata, flags, reason_code, properties) -> None:
        if reason_code.is_failure:
            self._count("connect_failures")
            self._set_state("reconnecting", f"the broker refused the connection: {reason_code}")
            return
        self._count("connects")
        self._set_state("connected")
        # retained topics first: a viewer that subscribes now gets the newest hello and "online"
        try:
            self._loop.call_soon_threadsafe(self._announce)
        except RuntimeError:  # the event loop has closed: the gateway is stopping
            pass

    def _on_disconnect(self, client, userdata, flags, reason_code, properties) -> None:
        if self.state != "connected":  # a refused or failed attempt: its own reason is kept
            return
        self._count("disconnects")
        self._set_state("reconnecting", f"disconnected from the broker: {reason_code}")

    def _on_connect_fail(self, client, userdata) -> None:
        self._count("connect_failures")
        self._set_state("reconnecting", f"cannot reach the broker at {self.settings.host}:{self.settings.port}")

    def _set_state(self, state: str, error: str | None = None) -> None:
        with self._lock:
            if self.state == "stopped":
                return
            if state != self.state:
                self.since = time.time()
            self.state = state
            if error is not None:
                self.last_error = error

    def _count(self, name: str, n: int = 1) -> None:
        with self._lock:
            self.counts[name] += n

    # -- the event loop ---------------------------------------------------------------------
    def tap(self, message: dict[str, Any]) -> None:
        """Every message the hub publishes, in order; only queues (never blocks)."""
        kind = message.get("type")
        if kind == "sample":
            self._batch.append(message)
            if self._q.due(message["t"]):
                self._enqueue(_Outgoing(f"{self.base}/q", wire.dumps(compact_sample(message)).encode()))
                self._hand_over()
        elif kind == "stats":
            self._enqueue(_Outgoing(f"{self.base}/stats", wire.dumps(message).encode()))
        elif kind in ("status", "config"):  # the retained hello must say what a new viewer sees now
            self._flush_batch()
            self._enqueue_hello()
            if kind == "status":
                self._enqueue_status()

    def _announce(self) -> None:
        self._enqueue_hello()
        self._enqueue_status()
        self._hand_over()

    def _enqueue_hello(self) -> None:
        hello = {**self.gateway.hello(role="viewer"), "role": "viewer", "shared": True}
        self._enqueue(_Outgoing(f"{self.base}/hello", wire.dumps(hello).encode(), qos=1, retain=True))

    def _enqueue_status(self) -> None:
        self._enqueue(_Outgoing(f"{self.base}/status", self._status_payload("online"), qos=1, retain=True))

    def _status_payload(self, state: str, reason: str | None = None) -> bytes:
        status = {"state": state, "stream": self.gateway.name, "gateway": f"imuscope {__version__}",
                  "source_state": self.gateway.source_state, "rx": round(time.time(), 6)}
        if reason is not None:
            status["reason"] = reason
        return wire.dumps(status).encode()

    def _flush_batch(self) -> None:
        if self._batch:
            batch, self._batch = self._batch, []
            self._enqueue(_Outgoing(f"{self.base}/samples", wire.dumps({"type": "samples", "samples": batch}).encode()))

    def _enqueue(self, item: _Outgoing) -> None:
        if len(self._outbox) >= OUTBOX_LIMIT:
            self._outbox.popleft()
            self._count("dropped_queue_full")
        self._outbox.append(item)
        if self._wake is not None:
            self._wake.set()

    def _hand_over(self) -> None:
        """Gives paho what the in-flight limit allows. Offline, the outbox is emptied (QoS 0 messages
        counted as dropped): on (re)connection a fresh hello and status are queued first."""
        if self.state != "connected":
            lost = sum(1 for item in self._outbox if item.qos == 0)
            self._outbox.clear()
            self._count("dropped_offline", lost)
            return
        while self._inflight and self._inflight[0].is_published():
            self._inflight.popleft()
        while self._outbox and len(self._inflight) < INFLIGHT_LIMIT:
            item = self._outbox[0]
            info = self.client.publish(item.topic, item.payload, qos=item.qos, retain=item.retain)
            if info.rc == paho.MQTT_ERR_QUEUE_SIZE:
                return  # paho's QoS 1 queue is full: try again on the next round
            self._outbox.popleft()
            if info.rc != paho.MQTT_ERR_SUCCESS:  # the connection went away just now
                self._count("dropped_offline", int(item.qos == 0))
                continue
            self._count("published")
            if item.qos == 0:
                self._inflight.append(info)

    async def _run(self) -> None:
        """Every SAMPLES_BATCH_S: the samples batch; between, whatever waits in the outbox."""
        next_batch = time.monotonic() + SAMPLES_BATCH_S
        while True:
            try:
                await asyncio.wait_for(self._wake.wait(), max(0.0, next_batch - time.monotonic()))
            except TimeoutError:
                pass
            self._wake.clear()
            if time.monotonic() >= next_batch:
                self._flush_batch()
                next_batch = max(next_batch + SAMPLES_BATCH_S, time.monotonic())
            self._hand_over()
            if self._outbox and self.state == "connected":
                await asyncio.sleep(0.005)  # the in-flight window is full: let paho's thread write

    # -- as a stream feature (gateway/stream_feature.py) ----------------------------------------
    def open(self) -> None:
        self.start()

    def close(self) -> None:
        self.stop()

    def health(self) -> dict[str, Any]:
        return {"mqtt": self.snapshot()}

    def link_stats(self) -> dict[str, Any]:
        return {"broker": self.snapshot()["state"]}  # connected | reconnecting | ...

    def snapshot(self) -> dict[str, Any]:
        """How the broker link is, for /healthz (no credentials)."""
        with self._lock:
            return {"url": self.settings.url, "topics": f"{self.base}/#", "state": self.state,
                    "connected": self.state == "connected", "since": round(self.since, 3),
                    "last_error": self.last_error, "queued": len(self._outbox), "q_rate_hz": self.settings.rate_hz,
                    **self.counts}


def add_publishers(settings: MqttSettings, streams) -> list[StreamPublisher]:
    """One publisher per stream, plugged in as its feature (the server opens it once the port is bound)."""
    return [stream.add_feature(StreamPublisher(stream, settings)) for stream in streams]


def start_publishers(settings: MqttSettings, streams) -> list[StreamPublisher]:
    """One publisher per stream of a running server, plugged in and started (inside its event loop)."""
    publishers = add_publishers(settings, streams)
    for publisher in publishers:
        publisher.start()
    return publishers


def stop_publishers(publishers: list[StreamPublisher]) -> None:
    """Stops publishers started with `start_publishers` and unplugs them."""
    for publisher in publishers:
        publisher.stop()
        publisher.gateway.remove_feature(publisher)
