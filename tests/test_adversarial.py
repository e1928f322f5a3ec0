"""The gateway attacked from outside: who becomes the operator, and that no client can take slots,
descriptors, a core or the process. Each test reproduces a finding of the attack review (issue 9).

Everything runs on loopback: a real gateway, real sockets, the clients written here.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import json
import os
import resource
import socket
import struct
import subprocess
import sys
import time
import urllib.error
import urllib.request

import pytest
from websockets.asyncio.client import connect

from conftest import ROOT, timeout_s
from gateway.serve.access import AccessPolicy
from gateway.serve.admission import Admission, Limits
from gateway.sources.simulated import SimulatorSource
from gateway_harness import running_gateway, status_of, wait_until


def http_get(port: int, path: str, host: str | None = None) -> tuple[int, bytes]:
    request = urllib.request.Request(f"http://127.0.0.1:{port}{path}")
    if host is not None:
        request.add_header("Host", host)
    try:
        with urllib.request.urlopen(request, timeout=timeout_s(5)) as response:
            return response.status, response.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


def upgrade_request(port: int, path: str = "/ws", host: str | None = None, extra: str = "") -> bytes:
    key = base64.b64encode(os.urandom(16)).decode()
    return (f"GET {path} HTTP/1.1\r\nHost: {host or f'127.0.0.1:{port}'}\r\nUpgrade: websocket\r\n"
            f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n{extra}\r\n").encode()


# -- who is the operator ------------------------------------------------------------------------

async def _forward(reader, writer):
    try:
        while data := await reader.read(65536):
            writer.write(data)
            await writer.drain()
    except (ConnectionError, asyncio.CancelledError):
        pass
    finally:
        writer.close()


@contextlib.asynccontextmanager
async def tcp_forwarder(target_port: int):
    """A same-host TCP forwarder (what an SSH tunnel or a tunnel agent is): every visitor arrives
    from 127.0.0.1."""
    async def handle(client_reader, client_writer):
        upstream_reader, upstream_writer = await asyncio.open_connection("127.0.0.1", target_port)
        await asyncio.gather(_forward(client_reader, upstream_writer), _forward(upstream_reader, client_writer))

    server = await asyncio.start_server(handle, "127.0.0.1", 0)
    try:
        yield server.sockets[0].getsockname()[1]
    finally:
        server.close()


async def test_behind_a_same_host_forwarder_no_token_is_401_and_the_operator_needs_its_token():
    access = AccessPolicy(share=True)
    async with running_gateway(SimulatorSource("rest", 100.0), access=access) as gw:
        assert await status_of(gw.url) == 401  # loopback itself is no role
        async with tcp_forwarder(gw.port) as port:
            assert await status_of(f"ws://127.0.0.1:{port}/ws") == 401
            assert (await status_of(f"ws://127.0.0.1:{port}/ws?token={access.viewer_token}"))["role"] == "viewer"
            hello = await status_of(f"ws://127.0.0.1:{port}/ws?token={access.operator_token}")
            assert hello["role"] == "operator"


def raw_status(port: int, request: bytes) -> int:
    """The HTTP status a raw request gets."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout_s(5)) as sock:
        sock.sendall(request)
        return int(sock.recv(4096).split(b" ", 2)[1])


async def test_dns_rebinding_a_foreign_host_name_gets_421_on_every_path():
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw:  # not shared: loopback is the desk
        evil = f"attacker.example:{gw.port}"
        request = upgrade_request(gw.port, host=evil, extra=f"Origin: http://{evil}\r\n")
        assert await asyncio.to_thread(raw_status, gw.port, request) == 421
        assert (await asyncio.to_thread(http_get, gw.port, "/healthz", evil))[0] == 421
        assert (await asyncio.to_thread(http_get, gw.port, "/", evil))[0] == 421
        # the names this machine answers to still work, and so do IP addresses
        assert (await status_of(gw.url, origin=f"http://127.0.0.1:{gw.port}"))["type"] == "hello"
        assert (await status_of(f"ws://localhost:{gw.port}/ws"))["type"] == "hello"
        assert (await asyncio.to_thread(http_get, gw.port, "/healthz", f"localhost:{gw.port}"))[0] == 200


async def test_an_allowed_host_name_is_answered():
    access = AccessPolicy(share=True, allowed_hosts=("imu.example.org",))
    async with running_gateway(SimulatorSource("rest", 100.0), access=access) as gw:
        token = f"?token={access.viewer_token}"
        request = upgrade_request(gw.port, path="/ws" + token, host="imu.example.org",
                                  extra="Origin: https://imu.example.org\r\n")
        assert await asyncio.to_thread(raw_status, gw.port, request) == 101
        assert (await asyncio.to_thread(http_get, gw.port, "/healthz", "imu.example.net"))[0] == 421


# -- slots ---------------------------------------------------------------------------------------

def reset(sock: socket.socket) -> None:
    """Close with an RST (SO_LINGER 0), as a crashed or hostile peer does."""
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    sock.close()


@pytest.mark.slow
async def test_connections_reset_right_after_the_handshake_give_their_slots_back():
    """Before the fix, 186 of 400 such resets stayed in the hub for good (a cap of 200 then
    refused everyone)."""
    async with running_gateway(SimulatorSource("motion", 400.0), max_viewers=1000) as gw:
        def churn(i: int) -> None:  # resets at every moment of the greeting: before, during, after hello
            sock = socket.create_connection(("127.0.0.1", gw.port))
            sock.sendall(upgrade_request(gw.port))
            if i % 2:
                sock.recv(1 + 50 * (i % 9))
            reset(sock)

        for i in range(400):
            await asyncio.to_thread(churn, i)
            if i % 4 == 0:
                await asyncio.sleep(0.0005 * (i % 8))
        await wait_until(lambda: not gw.hub.viewers and gw.server.admission.tcp_open == 0
                         and not any(gw.server.admission.ws_by_role.values()), what="every slot back")
        assert (await status_of(gw.url))["type"] == "hello"  # the port still admits


async def test_one_viewer_token_holder_cannot_lock_out_others_or_the_operator():
    access = AccessPolicy(share=True)
    admission = Admission(Limits(max_viewers=20, per_client=4, per_peer=64))
    async with running_gateway(SimulatorSource("rest", 100.0), access=access, admission=admission) as gw:
        viewer_url = f"{gw.url}?token={access.viewer_token}"
        async with contextlib.AsyncExitStack() as stack:
            for _ in range(4):
                ws = await stack.enter_async_context(connect(viewer_url))
                await ws.recv()
            assert await status_of(viewer_url) == 503  # the fifth from the same client
            hello = await status_of(f"{gw.url}?token={access.operator_token}")
            assert hello["role"] == "operator"
        await wait_until(lambda: not any(admission.ws_by_client.values()), what="client slots back")
        assert (await status_of(viewer_url))["role"] == "viewer"


async def test_viewers_filling_the_cap_leave_the_operator_its_reserve():
    access = AccessPolicy(share=True)
    admission = Admission(Limits(max_viewers=3))
    async with running_gateway(SimulatorSource("rest", 100.0), access=access, admission=admission) as gw:
        async with contextlib.AsyncExitStack() as stack:
            for _ in range(3):
                ws = await stack.enter_async_context(connect(f"{gw.url}?token={access.viewer_token}"))
                await ws.recv()
            assert await status_of(f"{gw.url}?token={access.viewer_token}") == 503
            assert (await status_of(f"{gw.url}?token={access.operator_token}"))["role"] == "operator"


async def test_behind_a_trusted_proxy_clients_are_counted_by_their_forwarded_address():
    access = AccessPolicy(share=True)
    admission = Admission(Limits(max_viewers=50, per_client=2, trusted_proxies=(__import__("ipaddress")
                                                                              .ip_network("127.0.0.1/32"),)))
    async with running_gateway(SimulatorSource("rest", 100.0), access=access, admission=admission) as gw:
        url = f"{gw.url}?token={access.viewer_token}"
        async with contextlib.AsyncExitStack() as stack:
            for client in ("203.0.113.7", "203.0.113.7", "198.51.100.1", "198.51.100.1"):
                ws = await stack.enter_async_context(
                    connect(url, additional_headers={"X-Forwarded-For": f"10.9.9.9, {client}"}))
                await ws.recv()
            assert await status_of(url, additional_headers={"X-Forwarded-For": "203.0.113.7"}) == 503
            assert (await status_of(url, additional_headers={"X-Forwarded-For": "192.0.2.55"}))["role"] == "viewer"


async def test_from_an_untrusted_peer_a_forwarded_address_is_not_believed():
    access = AccessPolicy(share=True)
    admission = Admission(Limits(max_viewers=50, per_client=2))
    async with running_gateway(SimulatorSource("rest", 100.0), access=access, admission=admission) as gw:
        url = f"{gw.url}?token={access.viewer_token}"
        async with contextlib.AsyncExitStack() as stack:
            for n in range(2):
                ws = await stack.enter_async_context(connect(url, additional_headers={"X-Forwarded-For": f"192.0.2.{n}"}))
                await ws.recv()
            assert await status_of(url, additional_headers={"X-Forwarded-For": "192.0.2.99"}) == 503


# -- what one connection can cost ----------------------------------------------------------------

def masked_frame(opcode: int, payload: bytes = b"") -> bytes:
    mask = os.urandom(4)
    body = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
    return bytes([0x80 | opcode, 0x80 | len(payload)]) + mask + body


async def test_a_ping_flood_is_cut_and_the_other_viewer_keeps_its_rate():
    async with running_gateway(SimulatorSource("motion", 100.0)) as gw:
        async with connect(gw.url) as watcher:
            await watcher.recv()
            sock = await asyncio.to_thread(socket.create_connection, ("127.0.0.1", gw.port))
            sock.sendall(upgrade_request(gw.port))
            sock.settimeout(timeout_s(5))
            assert b" 101 " in await asyncio.to_thread(sock.recv, 4096)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # and never read again
            ping = masked_frame(0x9, b"x" * 100)
            cut_after = None

            def flood():
                nonlocal cut_after
                started = time.monotonic()
                try:
                    while time.monotonic() - started < timeout_s(5):
                        sock.sendall(ping * 50)
                except OSError:
                    cut_after = time.monotonic() - started

            flooder = asyncio.create_task(asyncio.to_thread(flood))
            received = 0
            async with asyncio.timeout(timeout_s(10)):
                while not flooder.done():
                    received += len(json.loads(await watcher.recv()).get("samples", [None]))
            sock.close()
            assert cut_after is not None and cut_after < 2.0, cut_after
            assert gw.server.admission.stats.refused["ping-flood"] == 1
            assert received > 0


async def test_json_nested_thousands_deep_is_answered_bad_json_and_the_connection_lives():
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            for text in ("[" * 4000, "[" * 2000 + "]" * 2000, '{"type":' * 500, '{"type":"tare","x":NaN}'):
                await ws.send(text)
                async with asyncio.timeout(timeout_s(5)):
                    while (reply := json.loads(await ws.recv()))["type"] not in ("ack", "error"):
                        pass
                assert reply["type"] == "error" and reply["error"] == "bad-json", reply
            await ws.send(json.dumps({"type": "tare"}))
            async with asyncio.timeout(timeout_s(5)):
                while (reply := json.loads(await ws.recv()))["type"] not in ("ack", "error"):
                    pass
            assert reply["type"] == "ack"


@pytest.mark.slow
def test_half_open_connections_cannot_starve_the_port_under_a_small_descriptor_limit(tmp_path):
    """256 descriptors; 400 connections that never send a request, from 40 loopback addresses:
    /healthz answers throughout, and the log holds no traceback."""
    def limit():
        resource.setrlimit(resource.RLIMIT_NOFILE, (256, 256))

    log = open(tmp_path / "gateway.log", "w+")
    proc = subprocess.Popen([sys.executable, "-m", "gateway", "--source", "sim", "--port", "0"], cwd=ROOT,
                            stdout=log, stderr=subprocess.STDOUT, preexec_fn=limit,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    socks = []
    try:
        deadline = time.monotonic() + timeout_s(20)
        port = None
        while port is None and time.monotonic() < deadline:
            text = (tmp_path / "gateway.log").read_text()
            if "dashboard at http://127.0.0.1:" in text:
                port = int(text.split("dashboard at http://127.0.0.1:", 1)[1].split("/", 1)[0])
            time.sleep(0.05)
        assert port is not None, (tmp_path / "gateway.log").read_text()
        answered = 0
        for n in range(400):
            s = socket.socket()
            s.bind((f"127.0.0.{2 + n % 40}", 0))
            s.setblocking(False)
            s.connect_ex(("127.0.0.1", port))
            socks.append(s)
            if n % 50 == 49:
                status, body = http_get(port, "/healthz")
                assert status == 200 and json.loads(body)["status"] == "ok"
                answered += 1
        assert answered == 8
        status, body = http_get(port, "/healthz")
        assert status == 200
        assert json.loads(body)["connections"]["half_open_closed"] > 0
    finally:
        for s in socks:
            s.close()
        proc.terminate()
        proc.wait(timeout_s(10))
    text = (tmp_path / "gateway.log").read_text()
    assert "Traceback" not in text and len(text.splitlines()) < 20, text[-3000:]


# -- what a viewer may read ----------------------------------------------------------------------

class SecretPathSource(SimulatorSource):
    """The simulator, described the way a replay of a file deep in someone's home is."""

    def __init__(self) -> None:
        super().__init__("rest", 100.0)
        self.kind, self.spec = "replay", "replay:/home/ada/secret-project/run.csv@2"
        self.description = "recording /home/ada/secret-project/run.csv at 2x"


async def test_a_viewer_gets_names_not_paths_and_the_operator_gets_both():
    access = AccessPolicy(share=True)
    async with running_gateway(SecretPathSource(), access=access) as gw:
        viewer = await status_of(f"{gw.url}?token={access.viewer_token}")
        assert viewer["source"]["spec"] == "replay:run.csv@2"
        assert "/home" not in json.dumps(viewer) and "secret-project" not in json.dumps(viewer)
        operator = await status_of(f"{gw.url}?token={access.operator_token}")
        assert operator["source"]["spec"] == "replay:/home/ada/secret-project/run.csv@2"


async def test_an_unknown_stream_lists_the_stream_names_to_the_operator_only():
    access = AccessPolicy(share=True)
    async with running_gateway(SimulatorSource("rest", 100.0), access=access) as gw:
        status, body = await asyncio.to_thread(http_get, gw.port, "/ws?stream=zzz")
        assert status == 404 and b"main" not in body
        status, body = await asyncio.to_thread(http_get, gw.port, f"/ws?stream=zzz&token={access.operator_token}")
        assert status == 404 and b"main" in body


async def test_a_source_status_detail_reaches_viewers_bounded_and_without_paths():
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            from gateway.sources import SourceStatus
            gw._on_status(SourceStatus("lost", "/dev/serial/by-id/usb-secret-if00: " + "x" * 100_000))
            async with asyncio.timeout(timeout_s(5)):
                while (m := json.loads(await ws.recv()))["type"] != "status":
                    pass
        assert len(m["detail"]) <= 200 and "/dev/serial" not in m["detail"]
        assert m["detail"].startswith("usb-secret-if00")


# -- one failure never ends the stream -----------------------------------------------------------

class FailingOnceSource(SimulatorSource):
    """The simulator, whose first run raises after a few samples (a bug nobody foresaw)."""

    def __init__(self) -> None:
        super().__init__("rest", 200.0)
        self.runs = 0

    async def events(self):
        self.runs += 1
        n = 0
        async for event in super().events():
            yield event
            n += 1
            if self.runs == 1 and n == 20:
                raise RuntimeError("boom")


async def test_a_source_that_raises_reports_error_and_is_restarted():
    source = FailingOnceSource()
    async with running_gateway(source) as gw:
        async with connect(gw.url) as ws:
            states = []
            async with asyncio.timeout(timeout_s(10)):
                while "connected" not in states[states.index("error"):] if "error" in states else True:
                    m = json.loads(await ws.recv())
                    if m["type"] == "status":
                        states.append(m["state"])
        assert source.runs == 2 and gw.source_failures == 1
        assert "boom" not in json.dumps(states)


async def test_a_sample_whose_processing_raises_costs_that_sample_only():
    async with running_gateway(SimulatorSource("motion", 200.0)) as gw:
        real = gw.pipeline.filter.update
        calls = {"n": 0}

        def flaky(*args):
            calls["n"] += 1
            if calls["n"] == 30:
                raise OverflowError("math range error")
            return real(*args)

        gw.pipeline.filter.update = flaky
        await wait_until(lambda: gw.sample_errors == 1 and gw.pipeline.samples > 100, what="the stream going on")
        assert gw.pipeline.filter.update is not flaky  # the filter was restarted


async def test_a_non_finite_number_reaches_viewers_as_null_never_as_nan():
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            gw.hub.publish({"type": "stats", "filter_health": {"bias_dps": [float("nan"), float("inf"), 1.0]}})
            async with asyncio.timeout(timeout_s(5)):
                while True:
                    raw = await ws.recv()
                    if '"filter_health"' in raw:
                        break
        strict = json.loads(raw, parse_constant=lambda name: pytest.fail(f"{name} on the wire"))
        assert strict["filter_health"]["bias_dps"] == [None, None, 1.0]


async def test_a_failed_recording_tells_viewers_what_not_where():
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw:
        class FullDisk:
            path = "/home/ada/secret/run.csv"

            def write(self, *_):
                raise OSError(28, "No space left on device")

            def close(self):
                pass

        async with connect(gw.url) as ws:
            await ws.recv()
            gw.recorder = FullDisk()
            async with asyncio.timeout(timeout_s(5)):
                while (m := json.loads(await ws.recv()))["type"] != "status":
                    pass
        assert m["detail"] == "recording stopped: No space left on device"
        assert "secret" in gw.recording_error  # the operator's /healthz keeps the path


def test_accept_errors_are_one_line_per_episode(capsys):
    admission = Admission(Limits())
    handler = admission.exception_handler(lambda loop, context: pytest.fail("passed on"))
    for _ in range(500):
        handler(None, {"message": "socket.accept() out of system resource", "exception": OSError(24, "Too many open files")})
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Too many open files" in err and admission.stats.accept_errors == 500


async def test_when_the_disk_fills_each_sample_reaches_the_filter_once():
    async with running_gateway(SimulatorSource("rest", 200.0)) as gw:
        updates = {"n": 0}
        real = gw.pipeline.filter.update

        def counting(*args):
            updates["n"] += 1
            return real(*args)

        class FullDisk:
            path = "full.csv"

            def write(self, *_):
                raise OSError(28, "No space left on device")

            def close(self):
                pass

        gw.pipeline.filter.update = counting
        before = gw.pipeline.samples
        gw.recorder = FullDisk()
        await wait_until(lambda: gw.pipeline.samples - before >= 50, what="50 samples")
        assert updates["n"] == gw.pipeline.samples - before  # before the fix: one more (processed twice)
        assert gw.recorder is None and gw.recording_error is not None


async def test_a_number_no_float_can_hold_is_answered_bad_json():
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            for text in ('{"type":"replay_control","action":"seek","t_s":' + "9" * 400 + "}",
                         '{"type":"replay_control","action":"speed","speed":1e400}'):
                await ws.send(text)
                async with asyncio.timeout(timeout_s(5)):
                    while (reply := json.loads(await ws.recv()))["type"] not in ("ack", "error"):
                        pass
                assert reply["type"] == "error" and reply["error"] == "bad-json", reply


@pytest.mark.parametrize("header", ["Host", "Origin", "X-Forwarded-For"])
async def test_a_repeated_host_origin_or_forwarded_header_is_400_with_one_log_line(header, caplog, capfd):
    """Two Host, Origin or X-Forwarded-For headers (which one counts is anyone's guess: a proxy and
    the gateway could each pick another) are refused with 400 before anything reads them; a flood of
    them logs one line, not a traceback each (websockets' Headers.get raised MultipleValuesError:
    500 and a traceback per request, before any authentication)."""
    values = {"Host": "127.0.0.1:{port}", "Origin": "http://127.0.0.1:{port}", "X-Forwarded-For": "10.0.0.{i}"}
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw:
        capfd.readouterr()
        statuses = []
        for i in range(30):
            twice = "".join(f"{header}: {values[header].format(port=gw.port, i=i + k)}\r\n" for k in range(2))
            if header == "Host":  # upgrade_request writes a Host of its own: the second one is this
                twice = twice.split("\r\n", 1)[1]
            path = "/ws" if i % 2 else "/healthz"
            statuses.append(await asyncio.to_thread(raw_status, gw.port, upgrade_request(gw.port, path, extra=twice)))
        assert statuses == [400] * 30
        assert (await status_of(gw.url))["type"] == "hello"  # and the gateway goes on
    err = capfd.readouterr().err
    assert not [r for r in caplog.records if r.exc_info], "a traceback was logged"
    assert "Traceback" not in err
    assert err.count("\n") == 1 and f"repeated {header} header" in err, err


# -- memory under viewer churn (issue 24, finding 6) ------------------------------------------------

@pytest.fixture
def gateway_gc_settings():
    """The collector as the gateway runs it (cli/main.py): the start frozen, collections rare."""
    import gc
    thresholds = gc.get_threshold()
    gc.collect()
    gc.freeze()
    gc.set_threshold(50_000, 50, 100)
    try:
        yield
    finally:
        gc.set_threshold(*thresholds)
        gc.unfreeze()


@pytest.mark.slow
async def test_finished_connections_are_collected_whatever_the_gc_settings(gateway_gc_settings):
    """Connections that lived long enough to reach the oldest generation (as every viewer of more
    than a few seconds does) are collected once they finish: with the gateway's thresholds no
    collection of that generation ran in 10k connections (RSS 54.8 -> 123.9 MB)."""
    import gc
    import weakref
    from gateway.serve.admission import COLLECT_EVERY_CLOSED, GuardedConnection
    count = COLLECT_EVERY_CLOSED + 30
    async with running_gateway(SimulatorSource("rest", 20.0), max_viewers=count) as gw:
        clients = []
        try:
            for _ in range(count):
                clients.append(ws := await connect(gw.url))
                await ws.recv()
            await wait_until(lambda: gw.server.admission.ws_by_role["viewer"] >= count, what="every connection admitted")
            gc.collect(1)  # what a long life does: the connections are in the oldest generation now
            served = [weakref.ref(o) for o in gc.get_objects(generation=2) if type(o) is GuardedConnection]
            assert len(served) >= count
        finally:
            await asyncio.gather(*(ws.close() for ws in clients))
        await wait_until(lambda: gw.server.admission.tcp_open == 0, what="every connection closed")
        await wait_until(lambda: sum(r() is not None for r in served) <= count - COLLECT_EVERY_CLOSED,
                         what="the finished connections collected", timeout=10)


async def test_a_viewer_cannot_churn_connections_faster_than_its_connect_rate():
    """One viewer-token holder opening and closing connections as fast as it can gets 503 past its
    connect rate (a burst, then CONNECTS_PER_S); the operator and other clients are not slowed."""
    access = AccessPolicy(share=True)
    admission = Admission(Limits(max_viewers=20, per_client=4, per_peer=64, viewer_connects_per_s=1.0,
                                 viewer_connect_burst=5))
    async with running_gateway(SimulatorSource("rest", 100.0), access=access, admission=admission) as gw:
        viewer_url = f"{gw.url}?token={access.viewer_token}"
        statuses = []
        for _ in range(12):
            hello = await status_of(viewer_url)
            statuses.append(hello if isinstance(hello, int) else 101)
        assert statuses[:5] == [101] * 5 and statuses.count(503) >= 6, statuses
        assert admission.stats.refused["connect-rate"] == statuses.count(503)
        assert (await status_of(f"{gw.url}?token={access.operator_token}"))["role"] == "operator"
