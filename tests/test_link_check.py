"""/healthz tells a page why its WebSocket was refused (a browser sees a refused handshake as a bare close):
`"token": "refused"` for no or a wrong token on a shared gateway, `"accepted"` for the viewer token, the whole
health for the operator. Nothing more is given away than the 401 of /ws already says."""

import asyncio
import json
import urllib.request

from gateway.serve.access import AccessPolicy
from gateway.sources.simulated import SimulatorSource

from conftest import timeout_s
from gateway_harness import running_gateway, status_of


def get_json(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=timeout_s(5)) as r:
        return json.loads(r.read())


async def test_healthz_says_whether_the_token_of_a_link_is_refused():
    access = AccessPolicy(share=True)
    async with running_gateway(SimulatorSource("rest", 100.0), access=access) as gw:
        for query in ("", "?token=guess", "?token=" + access.viewer_token[:-1]):
            assert await status_of(gw.url + query) == 401
            assert await asyncio.to_thread(get_json, gw.http_url + "/healthz" + query) == {"status": "ok", "token": "refused"}
        viewer = await asyncio.to_thread(get_json, gw.http_url + "/healthz?token=" + access.viewer_token)
        assert viewer == {"status": "ok", "token": "accepted"}
        operator = await asyncio.to_thread(get_json, gw.http_url + "/healthz?token=" + access.operator_token)
        assert operator["status"] == "ok" and "source" in operator and operator.get("token") != "refused"


async def test_a_gateway_that_is_not_shared_refuses_no_token():
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw:
        health = await asyncio.to_thread(get_json, gw.http_url + "/healthz?token=anything")
        assert health["status"] == "ok" and health.get("token") != "refused"
