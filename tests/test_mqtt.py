"""gateway/outputs/mqtt.py against real brokers started here on free loopback ports: Mosquitto (with
deploy/mosquitto's configuration and ACL), NATS's MQTT listener (plain MQTT, another implementation)
and a three-node NATS cluster."""

from __future__ import annotations

import asyncio
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from contextlib import asynccontextmanager, contextmanager
from pathlib import Path

import paho.mqtt.client as paho
import pytest

from conftest import ROOT, free_port, stop_process, timeout_s
from gateway.outputs import mqtt as mqtt_publisher
from gateway.cli.main import Parser
from gateway.serve.hub import Decimator
from gateway.serve.wire import compact_sample
from gateway.outputs.mqtt import (OUTBOX_LIMIT, MqttSettings, MqttUrlError,
                                    parse_mqtt_url, read_credentials, start_publishers, stop_publishers)
from gateway.sources import open_source
from gateway_harness import running_gateway, samples_of

DEPLOY = ROOT / "deploy" / "mosquitto"
GATEWAY_USER, GATEWAY_PASSWORD = "imuscope-gateway", "test-secret"
PREFIX = "imuscope"
# the tests reconnect fast; the gateway's defaults (0.5 s doubling to 30 s) are for real brokers
FAST = {"backoff_min_s": 0.1, "backoff_max_s": 0.5}


def port_open(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


def wait_ports(ports, proc: subprocess.Popen, log: Path, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s(timeout)
    while not all(port_open(p) for p in ports):
        if proc.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError(f"broker did not listen on {ports}:\n{log.read_text()[-3000:]}")
        time.sleep(0.02)


def need(binary: str) -> str:
    path = shutil.which(binary) or next((p for p in (f"/usr/sbin/{binary}", f"/usr/bin/{binary}")
                                         if os.access(p, os.X_OK)), None)
    if path is None:  # make test installs it (scripts/install-system-deps.sh): a missing one is a failure
        pytest.fail(f"{binary} is not installed: run scripts/install-system-deps.sh")
    return path


class Mosquitto:
    """Debian's mosquitto with deploy/mosquitto/mosquitto.conf, its listeners moved to free loopback
    ports and its files to `workdir`; the ACL is deploy/mosquitto/acl itself."""

    def __init__(self, workdir: Path) -> None:
        self.workdir = workdir
        self.tcp_port, self.ws_port = free_port(), free_port()
        passwd = workdir / "passwd"
        passwd.write_text(f"{GATEWAY_USER}:{GATEWAY_PASSWORD}\n")
        subprocess.run([need("mosquitto_passwd"), "-U", str(passwd)], check=True, timeout=timeout_s(10))
        self.conf = workdir / "mosquitto.conf"
        self.conf.write_text(self.test_config(passwd))
        self.log = workdir / "mosquitto.log"
        self.proc: subprocess.Popen | None = None

    def test_config(self, passwd: Path) -> str:
        text = (DEPLOY / "mosquitto.conf").read_text()
        for pattern, line in ((r"^listener 1883$", f"listener {self.tcp_port} 127.0.0.1"),
                              (r"^listener 9001$", f"listener {self.ws_port} 127.0.0.1"),
                              (r"^password_file .*$", f"password_file {passwd}"),
                              (r"^acl_file .*$", f"acl_file {DEPLOY / 'acl'}")):
            text, n = re.subn(pattern, line, text, flags=re.MULTILINE)
            assert n == 1, f"deploy/mosquitto/mosquitto.conf has no line {pattern}"
        if os.geteuid() == 0:
            text += "user root\n"  # else it drops to the mosquitto user, who cannot read pytest's tmp dirs
        return text

    @property
    def ws_url(self) -> str:
        return f"ws://127.0.0.1:{self.ws_port}"

    def start(self) -> None:
        with open(self.log, "ab") as log:
            self.proc = subprocess.Popen([need("mosquitto"), "-c", str(self.conf)], stdout=log, stderr=log)
        wait_ports([self.tcp_port, self.ws_port], self.proc, self.log)

    def stop(self) -> None:
        stop_process(self.proc)


NATS_NODE = """server_name: {name}
listen: 127.0.0.1:{client}
jetstream {{ store_dir: "{store}" }}
mqtt {{ listen: 127.0.0.1:{mqtt} }}
"""
NATS_CLUSTER = """cluster {{
  name: imuscope
  listen: 127.0.0.1:{route}
  routes: [{routes}]
}}
"""


class Nats:
    """Debian's nats-server with JetStream and its MQTT listener (which needs both, and a server_name);
    in a cluster, `routes` names the other nodes' cluster ports."""

    def __init__(self, workdir: Path, name: str = "n1", route_port: int | None = None,
                 routes: list[int] | None = None) -> None:
        self.name = name
        self.tcp_port, self.client_port = free_port(), free_port()
        store = workdir / f"{name}-js"
        store.mkdir()
        text = NATS_NODE.format(name=name, client=self.client_port, store=store, mqtt=self.tcp_port)
        if route_port is not None:
            text += NATS_CLUSTER.format(route=route_port,
                                        routes=", ".join(f"nats-route://127.0.0.1:{p}" for p in routes or []))
        self.conf = workdir / f"{name}.conf"
        self.conf.write_text(text)
        self.log = workdir / f"{name}.log"
        self.proc: subprocess.Popen | None = None

    def start(self, wait: bool = True) -> None:
        with open(self.log, "ab") as log:
            self.proc = subprocess.Popen([need("nats-server"), "-c", str(self.conf)], stdout=log, stderr=log)
        if wait:
            self.wait()

    def wait(self) -> None:
        wait_ports([self.tcp_port], self.proc, self.log, timeout=30)

    def stop(self) -> None:
        Mosquitto.stop(self)


@pytest.fixture
def mosquitto(tmp_path):
    broker = Mosquitto(tmp_path)
    broker.start()
    yield broker
    broker.stop()


@pytest.fixture
def nats(tmp_path):
    broker = Nats(tmp_path)
    broker.start()
    yield broker
    broker.stop()


@pytest.fixture(params=["mosquitto", "nats"])
def broker(request):
    return request.getfixturevalue(request.param)


class Subscriber:
    """A paho client (its own thread) that keeps every message of `topic`."""

    def __init__(self, port: int, topic: str = f"{PREFIX}/#", protocol=paho.MQTTv311, user=None, password=None,
                 client_id: str | None = None) -> None:
        self.topic = topic
        self.messages: list[paho.MQTTMessage] = []
        self.subscribed = threading.Event()
        self.lock = threading.Lock()
        self.client = paho.Client(paho.CallbackAPIVersion.VERSION2, protocol=protocol,
                                  client_id=client_id or f"test-{os.urandom(4).hex()}")
        if user is not None:
            self.client.username_pw_set(user, password)
        self.client.on_connect = lambda c, u, f, rc, p: c.subscribe(self.topic, qos=1) if not rc.is_failure else None
        self.client.on_subscribe = lambda c, u, mid, rcs, p: self.subscribed.set()
        self.client.on_message = self._on_message
        self.client.reconnect_delay_set(0.1, 0.5)
        self.client.connect_async("127.0.0.1", port, keepalive=30)
        self.client.loop_start()

    def _on_message(self, client, userdata, message) -> None:
        with self.lock:
            self.messages.append(message)

    def on(self, suffix: str) -> list[paho.MQTTMessage]:
        with self.lock:
            return [m for m in self.messages if m.topic.endswith("/" + suffix)]

    def json_on(self, suffix: str) -> list[dict]:
        return [json.loads(m.payload) for m in self.on(suffix)]

    def sample_seqs(self) -> list[int]:
        return [s["seq"] for batch in self.json_on("samples") for s in batch["samples"]]

    def close(self) -> None:
        self.client.disconnect()
        self.client.loop_stop()


@contextmanager
def subscriber(*args, **kwargs):
    sub = Subscriber(*args, **kwargs)
    try:
        yield sub
    finally:
        sub.close()


async def until(condition, timeout: float = 10.0, what: str = "condition"):
    """Polls `condition` (every 20 ms) until it is true; fails with `what` after `timeout` (scaled)."""
    deadline = time.monotonic() + timeout_s(timeout)
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        await asyncio.sleep(0.02)


def settings(port: int, **overrides) -> MqttSettings:
    return MqttSettings(**{"host": "127.0.0.1", "port": port, "prefix": PREFIX, "user": GATEWAY_USER,
                           "password": GATEWAY_PASSWORD, **FAST, **overrides})


@asynccontextmanager
async def publishing_gateway(port: int, spec: str = "sim:motion@100", **overrides):
    """An in-process gateway (its own /ws on a free port) publishing its stream to the broker at `port`."""
    source, _ = open_source(spec)
    async with running_gateway(source) as gateway:
        publishers = start_publishers(settings(port, **overrides), [gateway])
        try:
            yield gateway, publishers[0]
        finally:
            stop_publishers(publishers)


class WsViewer:
    """A /ws viewer collecting every live sample in the background."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.samples: list[dict] = []
        self.hello: dict | None = None
        self.task = asyncio.create_task(self._run())

    async def _run(self) -> None:
        from websockets.asyncio.client import connect
        async with connect(self.url) as ws:
            self.hello = json.loads(await ws.recv())
            async for text in ws:
                self.samples += samples_of(json.loads(text))

    async def close(self) -> None:
        self.task.cancel()
        await asyncio.gather(self.task, return_exceptions=True)


async def healthz(gateway) -> dict:
    """GET /healthz from a thread (the gateway answers on this event loop)."""
    def get() -> dict:
        with urllib.request.urlopen(gateway.http_url + "/healthz", timeout=timeout_s(5)) as response:
            return json.loads(response.read())
    return await asyncio.to_thread(get)


# --- the URL, the credentials, the options ------------------------------------------------------------

@pytest.mark.parametrize("url, expected", [
    ("mqtt://broker:1884/lab/imu", ("broker", 1884, "lab/imu", False)),
    ("mqtt://127.0.0.1", ("127.0.0.1", 1883, "imuscope", False)),
    ("mqtts://broker/x", ("broker", 8883, "x", True)),
    ("mqtt://[::1]:1883/p/", ("::1", 1883, "p", False)),
])
def test_a_broker_url_gives_host_port_prefix_and_tls(url, expected):
    assert parse_mqtt_url(url) == expected


@pytest.mark.parametrize("url, says", [
    ("http://broker/x", "mqtt://HOST:PORT/PREFIX"),
    ("mqtt://user:pw@broker/x", "no user or password in the URL"),
    ("mqtt://broker:99999/x", "Port out of range"),
    ("mqtt:///x", "no broker host"),
    ("mqtt://broker/a/+/b", "plain topic levels"),
    ("mqtt://broker/a//b", "plain topic levels"),
    ("mqtt://broker/x?y=1", "no query"),
])
def test_a_bad_broker_url_says_why(url, says):
    with pytest.raises(MqttUrlError, match=re.escape(says)):
        parse_mqtt_url(url)


def gateway_like_parser() -> Parser:
    parser = Parser(prog="python -m gateway")
    mqtt_publisher.add_arguments(parser)
    return parser


def parse_error(capsys, argv, environ=None) -> str:
    parser = gateway_like_parser()
    with pytest.raises(SystemExit) as exit_info:
        mqtt_publisher.settings_from_args(parser.parse_args(argv), parser, environ=environ or {})
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


@pytest.mark.parametrize("argv, says", [
    (["--mqtt", "tcp://broker"], "mqtt://HOST:PORT/PREFIX"),
    (["--mqtt", "mqtt://u:secret@broker"], "no user or password in the URL"),
    (["--mqtt", "mqtt://broker", "--mqtt-ca", "ca.pem"], "need an mqtts:// URL"),
    (["--mqtt", "mqtts://broker", "--mqtt-cert", "c.pem"], "go together"),
    (["--mqtt", "mqtts://broker", "--mqtt-ca", "/nonexistent/ca.pem"], "no such file"),
    (["--mqtt", "mqtt://broker", "--mqtt-password-file", "/nonexistent/pw"], "No such file"),
    (["--mqtt", "mqtt://broker", "--mqtt-rate", "0"], "0.1..1000 Hz"),
    (["--mqtt-password-file", "pw"], "needs --mqtt URL"),
])
def test_bad_mqtt_options_give_one_line_and_exit_2(capsys, argv, says):
    err = parse_error(capsys, argv)
    assert says in err
    assert "secret" not in err


def test_the_credentials_come_from_a_file_or_the_environment(tmp_path, capsys):
    file = tmp_path / "pw"
    file.write_text("\nimuscope-gateway:pa:ss word\n")
    assert read_credentials(file, {}) == ("imuscope-gateway", "pa:ss word")
    assert read_credentials(None, {"IMUSCOPE_MQTT_USER": "u", "IMUSCOPE_MQTT_PASSWORD": "p"}) == ("u", "p")
    assert read_credentials(None, {}) == (None, None)
    file.write_text("just-a-password\n")
    assert "USER:PASSWORD" in parse_error(capsys, ["--mqtt", "mqtt://b", "--mqtt-password-file", str(file)])
    parser = gateway_like_parser()
    args = parser.parse_args(["--mqtt", "mqtts://b:1/p", "--mqtt-rate", "10"])
    got = mqtt_publisher.settings_from_args(args, parser, environ={"IMUSCOPE_MQTT_USER": "u",
                                                                  "IMUSCOPE_MQTT_PASSWORD": "s3cret"})
    assert (got.user, got.password, got.rate_hz, got.tls, got.url) == ("u", "s3cret", 10.0, True, "mqtts://b:1/p")
    assert "s3cret" not in repr(got)  # the password is kept out of repr (logs, tracebacks)


def test_the_gateway_command_refuses_a_bad_mqtt_url_in_one_line():
    """Needs gateway/cli/main.py to call mqtt_publisher.add_arguments and settings_from_args."""
    result = subprocess.run([sys.executable, "-m", "gateway", "--source", "sim", "--mqtt", "mqtt://u:pw@h/x"],
                            cwd=ROOT, capture_output=True, text=True, timeout=timeout_s(30))
    assert result.returncode == 2, result.stderr
    assert result.stderr.count("\n") == 1 and "no user or password in the URL" in result.stderr


def test_the_decimator_lets_through_about_the_rate_asked():
    decimator = Decimator(30.0)
    passed = [t for t in (i / 100 for i in range(1000)) if decimator.due(t)]  # 10 s at 100 Hz
    assert 295 <= len(passed) <= 301
    assert max(b - a for a, b in zip(passed, passed[1:])) <= 0.041


def test_the_compact_message_keeps_only_seq_times_and_the_quaternion():
    sample = {"type": "sample", "seq": 7, "t": 0.07, "rx": 1.5, "q": {"w": 1.0, "x": 0.0, "y": 0.0, "z": 0.0},
              "euler_deg": {}, "accel_mps2": [0, 0, 9.8]}
    assert compact_sample(sample) == {"type": "sample", "seq": 7, "t": 0.07, "rx": 1.5,
                                      "q": {"w": 1.0, "x": 0.0, "y": 0.0, "z": 0.0}}


# --- real brokers -----------------------------------------------------------------------------------

async def test_a_subscriber_gets_the_retained_hello_and_the_samples_ws_viewers_get(broker):
    async with publishing_gateway(broker.tcp_port) as (gateway, publisher):
        viewer = WsViewer(gateway.url)
        await until(lambda: publisher.snapshot()["connected"] and viewer.samples, what="the broker connection")
        with subscriber(broker.tcp_port) as sub:  # subscribes after the hello went out: retained
            await until(lambda: len(sub.sample_seqs()) >= 100 and len(sub.on("q")) >= 20, what="100 samples")
            hello = sub.on("hello")[0]
            assert hello.retain
            hello = json.loads(hello.payload)
            assert (hello["type"], hello["frame"], hello["role"], hello["stream"]) == ("hello", "ENU", "viewer", "main")
            assert hello["units"]["accel_mps2"] == "m/s^2" and hello["filter"]["name"] == "complementary"
            assert hello["source"]["kind"] == "sim"
            status = sub.on("status")[0]
            assert status.retain and json.loads(status.payload)["state"] == "online"
            by_seq = {s["seq"]: s for s in viewer.samples}
            mqtt_samples = [s for batch in sub.json_on("samples") for s in batch["samples"]]
            seqs = [s["seq"] for s in mqtt_samples]
            assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))  # every one, in order
            assert all(s == by_seq[s["seq"]] for s in mqtt_samples if s["seq"] in by_seq)
            assert sum(s["seq"] in by_seq for s in mqtt_samples) >= 90  # the same seq, the same values
            qs = sub.json_on("q")  # (the newest may reach the broker's subscriber before the viewer)
            assert all(q == compact_sample(by_seq[q["seq"]]) for q in qs if q["seq"] in by_seq)
            assert sum(q["seq"] in by_seq for q in qs) >= len(qs) - 5
        await viewer.close()


async def test_the_q_topic_runs_at_the_rate_asked(mosquitto):
    async with publishing_gateway(mosquitto.tcp_port, rate_hz=20.0) as (gateway, publisher):
        with subscriber(mosquitto.tcp_port, topic=f"{PREFIX}/main/q") as sub:
            await until(lambda: len(sub.on("q")) >= 41, timeout=15, what="41 q messages")
            rx = [q["rx"] for q in sub.json_on("q")]
            rate = (len(rx) - 1) / (rx[-1] - rx[0])
            assert 17 <= rate <= 23, rate


async def test_a_clean_stop_leaves_a_retained_offline_status(mosquitto):
    async with publishing_gateway(mosquitto.tcp_port) as (gateway, publisher):
        await until(lambda: publisher.snapshot()["published"] > 10, what="publishing")
    with subscriber(mosquitto.tcp_port, topic=f"{PREFIX}/main/status") as sub:
        status = json.loads((await until(lambda: sub.on("status"), what="the status"))[0].payload)
        assert status["state"] == "offline" and status["reason"] == "gateway stopped"


async def test_a_gateway_that_vanishes_is_marked_offline_by_its_last_will(mosquitto, tmp_path):
    """A gateway process killed outright: the broker publishes its will."""
    script = (f"import asyncio, sys; sys.path[:0] = [{str(ROOT)!r}, {str(ROOT / 'tests')!r}]\n"
              "import test_mqtt\n"
              "async def main():\n"
              f"    async with test_mqtt.publishing_gateway({mosquitto.tcp_port}) as (g, p):\n"
              "        while not p.snapshot()['connected']: await asyncio.sleep(0.02)\n"
              "        print('connected', flush=True); await asyncio.Event().wait()\n"
              "asyncio.run(main())\n")
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=tmp_path, stdout=subprocess.PIPE, text=True)
    try:
        with subscriber(mosquitto.tcp_port, topic=f"{PREFIX}/main/status") as sub:
            assert proc.stdout.readline().strip() == "connected"
            await until(lambda: any(json.loads(m.payload)["state"] == "online" for m in sub.on("status")),
                        what="online")
            proc.kill()
            last = await until(lambda: [m for m in sub.on("status") if json.loads(m.payload)["state"] == "offline"],
                               timeout=30, what="the last will")  # the socket closes with the process
            assert json.loads(last[0].payload)["reason"] == "connection lost"
    finally:
        proc.kill()
        proc.wait()


async def test_a_broker_restart_mid_stream_is_survived_and_reported(mosquitto):
    async with publishing_gateway(mosquitto.tcp_port) as (gateway, publisher):
        viewer = WsViewer(gateway.url)
        await until(lambda: publisher.snapshot()["connected"], what="the first connection")
        mosquitto.stop()
        await until(lambda: publisher.snapshot()["state"] == "reconnecting", what="the loss noticed")
        health = await healthz(gateway)
        assert "mqtt" in health, "the stream's health must include 'mqtt': the publisher's snapshot (its StreamFeature.health)"
        assert health["mqtt"]["state"] == "reconnecting" and health["mqtt"]["connected"] is False
        # meanwhile the gateway's own viewers are served, and nothing piles up for the broker
        seen = len(viewer.samples)
        await until(lambda: len(viewer.samples) >= seen + 50, what="/ws samples while the broker is away")
        assert publisher.snapshot()["queued"] <= OUTBOX_LIMIT
        assert publisher.snapshot()["dropped_offline"] > 0
        mosquitto.start()
        with subscriber(mosquitto.tcp_port) as sub:
            await until(lambda: len(sub.sample_seqs()) >= 20, timeout=15, what="samples after the restart")
            assert json.loads(sub.on("hello")[0].payload)["type"] == "hello"  # retained again (no persistence)
        snap = publisher.snapshot()
        assert snap["state"] == "connected" and snap["connects"] >= 2 and snap["disconnects"] >= 1
        assert (await healthz(gateway))["mqtt"]["connected"] is True
        await viewer.close()


async def test_a_broker_never_reached_costs_the_gateway_nothing_but_counters():
    port = free_port()  # nothing listens there
    async with publishing_gateway(port, spec="sim:motion@400") as (gateway, publisher):
        viewer = WsViewer(gateway.url)
        await until(lambda: publisher.snapshot()["connect_failures"] >= 2, what="failed attempts")
        await until(lambda: len(viewer.samples) >= 400, what="/ws samples")
        snap = publisher.snapshot()
        assert snap["state"] == "reconnecting" and "cannot reach the broker" in snap["last_error"]
        assert snap["queued"] <= OUTBOX_LIMIT and snap["published"] == 0
        await viewer.close()


async def test_a_wrong_password_is_refused_and_said(mosquitto):
    async with publishing_gateway(mosquitto.tcp_port, password="wrong") as (gateway, publisher):
        await until(lambda: publisher.snapshot()["connect_failures"] >= 1, what="a refusal")
        snap = publisher.snapshot()
        assert not snap["connected"] and "refused" in snap["last_error"]
        assert "wrong" not in json.dumps(snap)


async def test_the_acl_lets_viewers_read_and_refuses_their_publish(mosquitto):
    async with publishing_gateway(mosquitto.tcp_port) as (gateway, publisher):
        await until(lambda: publisher.snapshot()["connected"], what="the gateway connected")
        with subscriber(mosquitto.tcp_port, topic=f"{PREFIX}/main/#") as reader, \
                subscriber(mosquitto.tcp_port, topic="unused/#", protocol=paho.MQTTv5) as viewer:
            await until(lambda: reader.subscribed.is_set() and viewer.subscribed.is_set()
                        and reader.on("hello"), what="both subscribed")
            refused = {}
            viewer.client.on_publish = lambda c, u, mid, rc, p: refused.setdefault("rc", rc)
            info = viewer.client.publish(f"{PREFIX}/main/hello", b'{"type":"hello","forged":true}', qos=1, retain=True)
            await until(lambda: "rc" in refused, what="the broker's answer")
            assert info.rc == paho.MQTT_ERR_SUCCESS and refused["rc"].is_failure  # v5 PUBACK: not authorized
            assert str(refused["rc"]) == "Not authorized"
            # the gateway's own publish after it arrives; a forged one, had it been taken, would come first
            marker = paho.Client(paho.CallbackAPIVersion.VERSION2)
            marker.username_pw_set(GATEWAY_USER, GATEWAY_PASSWORD)
            marker.connect("127.0.0.1", mosquitto.tcp_port)
            marker.loop_start()
            marker.publish(f"{PREFIX}/main/marker", b"after", qos=1).wait_for_publish(timeout_s(5))
            marker.disconnect()
            marker.loop_stop()
            await until(lambda: reader.on("marker"), what="the marker")
            assert all(b"forged" not in m.payload for m in reader.on("hello"))
        with subscriber(mosquitto.tcp_port, topic=f"{PREFIX}/main/hello") as late:
            hello = await until(lambda: late.on("hello"), what="the retained hello")
            assert b"forged" not in hello[0].payload


@pytest.mark.external
@pytest.mark.slow
async def test_nats_cluster_delivers_every_sample_on_the_other_nodes(tmp_path):
    """Three nats-server nodes in one cluster (JetStream clustered, which MQTT needs there), the gateway
    publishing to node 1, subscribers on nodes 2 and 3."""
    routes = [free_port() for _ in range(3)]
    nodes = [Nats(tmp_path, f"n{i + 1}", routes[i], [p for j, p in enumerate(routes) if j != i]) for i in range(3)]
    try:
        for node in nodes:
            node.start(wait=False)
        for node in nodes:
            node.wait()
        async with publishing_gateway(nodes[0].tcp_port) as (gateway, publisher):
            viewer = WsViewer(gateway.url)
            with subscriber(nodes[1].tcp_port) as sub2, subscriber(nodes[2].tcp_port) as sub3:
                await until(lambda: publisher.snapshot()["connected"] and sub2.subscribed.is_set()
                            and sub3.subscribed.is_set(), timeout=60, what="the cluster ready (JetStream leader)")
                # a subscription is live on the publishing node once its interest crossed the route: the
                # first sample it gets shows that (samples before it went nowhere, not lost)
                await until(lambda: all(s.sample_seqs() for s in (sub2, sub3)), timeout=30,
                            what="a first sample on nodes 2 and 3 (their interest reached node 1)")
                start = max(viewer.samples[-1]["seq"] if viewer.samples else 0,
                            *(max(s.sample_seqs(), default=0) for s in (sub2, sub3))) + 1
                wanted = set(range(start, start + 300))
                await until(lambda: all(wanted <= set(s.sample_seqs()) for s in (sub2, sub3))
                            and wanted <= {s["seq"] for s in viewer.samples}, timeout=30,
                            what="300 consecutive samples on nodes 2 and 3")
                ws_by_seq = {s["seq"]: s for s in viewer.samples}
                for sub in (sub2, sub3):
                    got = {s["seq"]: s for b in sub.json_on("samples") for s in b["samples"] if s["seq"] in wanted}
                    assert all(got[seq] == ws_by_seq[seq] for seq in wanted)
                # (the retained hello is checked on one node of each broker kind; across a NATS cluster
                # a retained message reaches a late subscriber on another node only after the stream
                # replicates, which this test does not wait for)
            await viewer.close()
    finally:
        for node in nodes:
            node.stop()
