"""Sharing safely: tokens and roles, Origin checks, the connection cap, rate limits, rotation,
late joiners, TLS. A shared gateway here treats loopback like any other network (the tests run on
loopback), so token-less connections are refused as a remote one would be."""

import asyncio
import json
import ssl
import subprocess
import sys

import pytest
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from gateway.serve.access import AccessPolicy
from gateway.sources.simulated import SimulatorSource

from conftest import ROOT, timeout_s
from gateway_harness import ask, running_gateway, status_of, wait_until


def shared():
    return AccessPolicy(share=True)


async def test_no_or_wrong_token_gets_no_data_and_tokens_give_their_roles():
    access = shared()
    async with running_gateway(SimulatorSource("rest", 100.0), access=access) as gw:
        assert await status_of(gw.url) == 401
        assert await status_of(gw.url + "?token=guess") == 401
        assert await status_of(gw.url + "?token=" + access.viewer_token[:-1]) == 401
        assert (await status_of(gw.url + "?token=" + access.viewer_token))["role"] == "viewer"
        hello = await status_of(gw.url + "?token=" + access.operator_token)
        assert hello["role"] == "operator" and hello["shared"] is True


async def test_a_viewer_cannot_control_the_operator_can():
    access = shared()
    async with running_gateway(SimulatorSource("rest", 100.0), access=access) as gw:
        async with connect(gw.url + "?token=" + access.viewer_token) as viewer:
            await viewer.recv()
            for request in ({"type": "tare"}, {"type": "set_filter", "name": "gyro"},
                            {"type": "calibrate", "action": "start"}, {"type": "rotate_viewer_token"}):
                reply, _ = await ask(viewer, request)
                assert reply["type"] == "error" and reply["error"] == "forbidden"
        assert gw.pipeline.filter.name == "complementary"
        async with connect(gw.url + "?token=" + access.operator_token) as operator:
            await operator.recv()
            assert (await ask(operator, {"type": "set_filter", "name": "gyro"}))[0]["type"] == "ack"
        assert gw.pipeline.filter.name == "gyro"


async def test_foreign_and_look_alike_origins_get_403():
    access = AccessPolicy(share=True, allowed_origins=("https://imu.example.org",))
    async with running_gateway(SimulatorSource("rest", 100.0), access=access) as gw:
        url = gw.url + "?token=" + access.viewer_token
        own = f"http://127.0.0.1:{gw.port}"
        assert (await status_of(url, origin=own))["type"] == "hello"
        assert (await status_of(url, origin="https://imu.example.org"))["type"] == "hello"
        assert (await status_of(url, origin=f"https://127.0.0.1:{gw.port}"))["type"] == "hello"  # behind TLS
        for origin in ("http://evil.example", f"{own}.evil.example", f"http://127.0.0.1:{gw.port + 1}",
                       "http://127.0.0.1", "null", "https://imu.example.org.evil", f"http://localhost:{gw.port}",
                       f"http://evil.example/{own}"):
            assert await status_of(url, origin=origin) == 403, origin


async def test_the_connection_cap_answers_503():
    async with running_gateway(SimulatorSource("rest", 100.0), max_viewers=2) as gw:
        async with connect(gw.url) as a, connect(gw.url) as b:
            await a.recv(), await b.recv()
            assert await status_of(gw.url) == 503
        await wait_until(lambda: not any(gw.server.admission.ws_by_role.values()), what="the two slots given back")
        assert (await status_of(gw.url))["type"] == "hello"  # room again once they left


@pytest.mark.slow
async def test_control_messages_are_rate_limited_and_abuse_is_cut():
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            replies = []
            for _ in range(30):
                replies.append((await ask(ws, {"type": "untare"}))[0])
            kinds = [r.get("error", r["type"]) for r in replies]
            assert kinds[:10] == ["ack"] * 10 and "rate-limited" in kinds
            with pytest.raises(ConnectionClosed):
                for _ in range(200):
                    await ws.send('{"type": "untare"}')
                    await asyncio.sleep(0)
                async with asyncio.timeout(timeout_s(5)):
                    while True:
                        await ws.recv()
            assert ws.close_code == 1008


async def test_rotating_the_viewer_token_cuts_the_old_viewers():
    access = shared()
    async with running_gateway(SimulatorSource("rest", 100.0), access=access) as gw:
        old = access.viewer_token
        async with connect(gw.url + "?token=" + old) as viewer, connect(gw.url + "?token=" + access.operator_token) as op:
            await viewer.recv(), await op.recv()
            reply, _ = await ask(op, {"type": "rotate_viewer_token"})
            new = reply["viewer_token"]
            assert new != old and len(new) >= 20
            with pytest.raises(ConnectionClosed):
                async with asyncio.timeout(timeout_s(5)):
                    while True:
                        await viewer.recv()
            assert viewer.close_code == 1008
        assert await status_of(gw.url + "?token=" + old) == 401
        assert (await status_of(gw.url + "?token=" + new))["role"] == "viewer"


@pytest.mark.slow
async def test_a_late_joiner_gets_the_recent_history_at_once():
    async with running_gateway(SimulatorSource("motion", 200.0)) as gw:
        await wait_until(lambda: gw.pipeline.samples >= 600, what="3 s of samples at 200 Hz")
        async with connect(gw.url) as ws:
            hello = json.loads(await ws.recv())
            history = json.loads(await ws.recv())
            live = json.loads(await ws.recv())
            while live["type"] not in ("sample", "samples"):
                live = json.loads(await ws.recv())
    assert hello["type"] == "hello" and history["type"] == "history"
    seqs = [s["seq"] for s in history["samples"]]
    assert len(seqs) > 100 and seqs == sorted(seqs)
    assert seqs[1] - seqs[0] == 4  # 200 Hz decimated to 50 Hz
    first_live = live["seq"] if live["type"] == "sample" else live["samples"][0]["seq"]
    # the history ends where the live stream goes on: no sample twice, and the gap is what was still
    # waiting in the hub (the newest few; up to 1 s on a machine this busy)
    assert 0 < first_live - seqs[-1] <= 200


@pytest.fixture(scope="module")
def certificate(tmp_path_factory):
    d = tmp_path_factory.mktemp("tls")
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj", "/CN=127.0.0.1",
                    "-addext", "subjectAltName=IP:127.0.0.1", "-keyout", str(d / "key.pem"), "-out", str(d / "cert.pem")],
                   check=True, capture_output=True)
    return d / "cert.pem", d / "key.pem"


async def test_tls_serves_wss(certificate):
    cert, key = certificate
    server = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    server.load_cert_chain(cert, key)
    client = ssl.create_default_context(cafile=str(cert))
    async with running_gateway(SimulatorSource("rest", 100.0), ssl_context=server) as gw:
        assert gw.url.startswith("wss://")
        assert (await status_of(gw.url, ssl=client))["type"] == "hello"
        with pytest.raises(ssl.SSLError):
            await status_of(gw.url, ssl=ssl.create_default_context())  # an untrusted certificate


def test_share_prints_links_and_never_logs_tokens(gateway_process):
    g = gateway_process("--source", "sim", "--share", "--host", "127.0.0.1")
    g.wait_for_line("operator link")
    links = [line for line in g.lines if " link " in line]  # (the bare address says it needs one of them)
    assert len(links) == 2 and "?token=" in links[0]
    viewer_token = links[0].rsplit("token=", 1)[1]
    async def visit():
        assert (await status_of(g.ws_url + "?token=" + viewer_token))["role"] == "viewer"
        await status_of(g.ws_url + "?token=wrong-token-xyz")
    asyncio.run(visit())
    output = g.stop()
    assert output.count(viewer_token) == 1  # only in the link printed at start
    assert "wrong-token-xyz" not in output


@pytest.mark.slow
def test_bad_share_options_are_one_line_errors():
    for args in (["--tls-cert", "x.pem"], ["--tls-cert", "x.pem", "--tls-key", "y.pem"], ["--max-viewers", "0"],
                 ["--allow-origin", "evil.example"]):
        r = subprocess.run([sys.executable, "-m", "gateway", "--source", "sim", *args], cwd=ROOT,
                           capture_output=True, text=True, timeout=timeout_s(30))
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
