"""The dashboard through a broker in a real browser (Debian's chromium via Playwright): the page is served by
a gateway, its data comes from Mosquitto over MQTT-over-WebSocket (`/?mqtt=ws://...&stream=main`)."""

from __future__ import annotations

import math
import threading
import urllib.error
import urllib.request

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s
from gateway.outputs.mqtt import start_publishers, stop_publishers
from gateway.sources import open_source
from gateway_harness import GatewayThread
from test_mqtt import mosquitto, settings  # noqa: F401 - the fixture

pytestmark = pytest.mark.browser


class PublishingGatewayThread(GatewayThread):
    """An in-process gateway (in a thread) publishing to the broker."""

    def __init__(self, broker_port: int, spec: str = "sim:motion@100") -> None:
        self.broker_port = broker_port
        self.publishers_stopped = threading.Event()
        super().__init__(lambda: open_source(spec)[0])

    async def serving(self, gateway) -> None:
        self.publishers = start_publishers(settings(self.broker_port), [gateway])
        await super().serving(gateway)
        self._stop_publishers()

    def _stop_publishers(self) -> None:
        if not self.publishers_stopped.is_set():
            stop_publishers(self.publishers)
            self.publishers_stopped.set()

    def stop_publishing(self) -> None:
        """The gateway stops publishing (cleanly: a retained "offline" status) and keeps serving its page."""
        self.loop.call_soon_threadsafe(self._stop_publishers)
        assert self.publishers_stopped.wait(timeout_s(10))


MQTT_BUNDLE = "/vendor/mqtt/dist/mqtt.esm.js"  # web/index.html's import map points here


def served(url: str) -> int:
    try:
        with urllib.request.urlopen(url, timeout=timeout_s(5)) as response:
            return response.status
    except urllib.error.HTTPError as exc:
        return exc.code


@pytest.fixture
def publishing_gateway_thread(mosquitto):  # noqa: F811
    gateway = PublishingGatewayThread(mosquitto.tcp_port)
    status = served(gateway.gateway.http_url + MQTT_BUNDLE)
    assert status == 200, (f"{MQTT_BUNDLE}: {status}; gateway/serve/http_routes.py ALLOWLIST needs "
                           '("/vendor/mqtt/dist/", "node_modules/mqtt/dist", (".js",), False)')
    yield gateway
    gateway.close()


def test_the_dashboard_shows_the_stream_through_the_broker(page: Page, mosquitto, publishing_gateway_thread):  # noqa: F811
    gateway = publishing_gateway_thread.gateway
    errors, sockets = [], []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("websocket", lambda ws: sockets.append(ws.url))
    page.goto(f"{gateway.http_url}/?mqtt={mosquitto.ws_url}&stream=main")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * 1000)
    page.wait_for_function("window.imuscope && window.imuscope.samplesReceived() > 100", timeout=timeout_s(15) * 1000)
    # the data came through the broker, not the gateway's /ws
    assert sockets and all(url.startswith(mosquitto.ws_url) for url in sockets), sockets
    assert page.evaluate("window.imuscope.hello().source.kind") == "sim"
    expect(page.get_by_test_id("shared-badge")).to_be_visible()  # a read-only view
    latest = page.evaluate("window.imuscope.latest()")
    assert math.sqrt(sum(v * v for v in latest["q"])) == pytest.approx(1.0, abs=1e-3)
    assert latest["accel_mps2"] and all(math.isfinite(v) for v in latest["accel_mps2"])  # full samples: charts
    assert page.evaluate("window.imuscope.droppedSamples()") == 0
    assert float(page.get_by_test_id("rate").inner_text()) == pytest.approx(100.0, rel=0.25)
    assert not page.evaluate("window.imuscope.tare()")  # nothing is sent back through the broker
    # the gateway stops publishing: its retained "offline" status shows as lost
    publishing_gateway_thread.stop_publishing()
    expect(page.get_by_test_id("connection")).to_have_text("lost", timeout=timeout_s(10) * 1000)
    assert not errors


def test_the_orientation_only_topic_drives_the_board(page: Page, mosquitto, publishing_gateway_thread):  # noqa: F811
    gateway = publishing_gateway_thread.gateway
    page.goto(f"{gateway.http_url}/?mqtt={mosquitto.ws_url}&stream=main&fields=q")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * 1000)
    page.wait_for_function("window.imuscope && window.imuscope.samplesReceived() > 30", timeout=timeout_s(15) * 1000)
    page.wait_for_function("""() => { const q = window.imuscope.boardQuaternion(), l = window.imuscope.latest().q;
                                      return q.every((v, i) => Math.abs(v - l[i]) < 1e-3); }""",
                           timeout=timeout_s(10) * 1000)
    assert float(page.get_by_test_id("rate").inner_text()) == pytest.approx(30.0, rel=0.3)


def test_a_bad_broker_url_is_said_on_the_page(page: Page, publishing_gateway_thread):
    gateway = publishing_gateway_thread.gateway
    page.goto(f"{gateway.http_url}/?mqtt=http://example.invalid&stream=main")
    expect(page.get_by_test_id("messages")).to_contain_text("?mqtt= needs ws://", timeout=timeout_s(10) * 1000)
    expect(page.get_by_test_id("connection")).to_have_text("disconnected")
