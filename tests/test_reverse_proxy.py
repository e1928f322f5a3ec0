"""The compose `proxy` profile's nginx configuration, run for real (Debian's nginx) in front of a
shared gateway: TLS, the WebSocket upgrade, tokens passing through, no token in the log."""

import asyncio
import json
import re
import socket
import ssl
import subprocess
import time
import urllib.request

import pytest
from websockets.asyncio.client import connect
from websockets.exceptions import InvalidStatus

from conftest import ROOT, free_port, stop_process, timeout_s

pytestmark = pytest.mark.external  # nginx

TEMPLATE = ROOT / "deploy" / "nginx" / "imuscope.conf.template"


@pytest.fixture
def nginx_in_front(tmp_path, gateway_process):
    g = gateway_process("--source", "sim", "--share", "--host", "127.0.0.1")
    token = g.wait_for_line("viewer link").rsplit("token=", 1)[1].strip()
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj", "/CN=127.0.0.1",
                    "-addext", "subjectAltName=IP:127.0.0.1", "-keyout", str(tmp_path / "key.pem"),
                    "-out", str(tmp_path / "cert.pem")], check=True, capture_output=True)
    port = free_port()
    values = {"GATEWAY_UPSTREAM": g.http_url.removeprefix("http://"), "PROXY_PORT": f"127.0.0.1:{port}",
              "TLS_CERT": str(tmp_path / "cert.pem"), "TLS_KEY": str(tmp_path / "key.pem")}
    server = re.sub(r"\$\{(\w+)\}", lambda m: values[m.group(1)], TEMPLATE.read_text())
    server = server.replace("access_log /dev/stdout", f"access_log {tmp_path}/access.log")
    conf = tmp_path / "nginx.conf"
    conf.write_text(f"""daemon off; pid {tmp_path}/nginx.pid; error_log {tmp_path}/error.log;
events {{}}
http {{ client_body_temp_path {tmp_path}; proxy_temp_path {tmp_path}; fastcgi_temp_path {tmp_path};
       uwsgi_temp_path {tmp_path}; scgi_temp_path {tmp_path};
{server}
}}""")
    nginx = subprocess.Popen(["nginx", "-c", str(conf), "-p", str(tmp_path)], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + timeout_s(10)
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                break
        time.sleep(0.05)
    context = ssl.create_default_context(cafile=str(tmp_path / "cert.pem"))
    yield f"wss://127.0.0.1:{port}/ws", f"https://127.0.0.1:{port}", token, context, tmp_path
    stop_process(nginx)


def test_viewers_connect_through_nginx_and_tokens_stay_out_of_its_log(nginx_in_front):
    ws_url, https_url, token, context, logs = nginx_in_front

    async def go():
        async with connect(f"{ws_url}?token={token}", ssl=context, origin=https_url) as ws:
            hello = json.loads(await ws.recv())
            samples = 0
            async with asyncio.timeout(timeout_s(10)):
                while samples < 50:
                    m = json.loads(await ws.recv())
                    samples += len(m["samples"]) if m["type"] in ("samples", "history") else m["type"] == "sample"
        with pytest.raises(InvalidStatus) as refused:
            async with connect(f"{ws_url}?token=wrong", ssl=context):
                pass
        # the proxy runs on this host, so every visitor reaches the gateway from 127.0.0.1: a
        # visitor without a token must still get no role (it once got the operator's)
        with pytest.raises(InvalidStatus) as anonymous:
            async with connect(ws_url, ssl=context, origin=https_url):
                pass
        return hello, refused.value.response.status_code, anonymous.value.response.status_code

    hello, refused, anonymous = asyncio.run(go())
    assert hello["type"] == "hello" and hello["role"] == "viewer"
    assert refused == 401 and anonymous == 401
    page = urllib.request.urlopen(https_url + "/", context=context, timeout=timeout_s(5)).read()
    assert b"<html" in page.lower()
    log = (logs / "access.log").read_text()
    assert "/ws" in log and token not in log and "wrong" not in log
