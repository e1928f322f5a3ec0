"""The dashboard survives what it is sent (issue 24 findings 1 and 11), in a real browser (Debian's chromium
via Playwright): every message type's schema example, mutated field by field (null, a wrong type, 1e300,
-1e300, 1e400 (Infinity once parsed), NaN (no JSON), a huge list), over a real WebSocket and through a real
Mosquitto, while good samples keep coming. The frame rate stays up, the samples keep being shown, the page
says in plain words that a message could not be shown, and a good hello after the bad ones is taken.

Over /ws the page is served by a small server of this test (the gateway's own static routes, and a /ws that
sends what the test says): a real gateway never sends these, which is the point."""

from __future__ import annotations

import asyncio
import copy
import json
import math
import re
import threading

import jsonschema
import paho.mqtt.client as paho
import pytest
from playwright.sync_api import Page, TimeoutError as PlaywrightTimeout, expect
from websockets.asyncio.server import serve

from conftest import ROOT, timeout_s
from gateway.serve.http_routes import static_response
from gateway.serve.server import WEB_ROOT
from test_mqtt import GATEWAY_PASSWORD, GATEWAY_USER, Mosquitto

pytestmark = pytest.mark.browser

EXAMPLES = ROOT / "protocol" / "v1" / "examples"
MS = 1000


def example(kind: str, case: str = "full") -> dict:
    return copy.deepcopy(next(e["message"] for e in json.loads((EXAMPLES / f"{kind}.json").read_text())
                              if e["case"] == case))


def good_hello(**changes) -> dict:
    """A hello a page takes: one stream, a running filter, no comparison, a calibration summary."""
    h = example("hello")
    h.update(state="connected", stream="main", filter={"name": "complementary", "params": {}}, compare=None,
             filters=[{"name": "complementary", "params": {}}], source={"kind": "sim", "spec": "sim:motion@100",
                                                                       "description": "simulated board"},
             streams=[{"name": "main", "kind": "sim", "spec": "sim:motion@100", "description": "simulated board",
                       "state": "connected"}], device=None)
    h.update(changes)
    return h


def sample(seq: int) -> dict:
    """A plain, valid sample at 100 Hz of sensor time, turning slowly about z."""
    half = 0.5 * math.radians(seq % 360)
    return {"type": "sample", "seq": seq, "t": seq / 100, "rx": seq / 100,
            "q": {"w": math.cos(half), "x": 0.0, "y": 0.0, "z": math.sin(half)},
            "accel_mps2": [0.0, 0.0, 9.81], "gyro_radps": [0.0, 0.0, 0.17], "mag_uT": [20.0, 0.0, -40.0]}


def _paths(value, prefix=()):
    """Every path (a tuple of keys) into a message, the root excluded (lists: their first item)."""
    if isinstance(value, dict):
        items = list(value.items())
    elif isinstance(value, list):
        items = [(0, value[0])] if value else []
    else:
        return
    for key, v in items:
        yield (*prefix, key)
        yield from _paths(v, (*prefix, key))


HOSTILE = (None, "x", True, {}, 1e300, -1e300, "1e400", "NaN", "HUGE")
_RAW = "\u0000hostile\u0000"


def _text(message: dict, path: tuple, value) -> str:
    """The message as the wire would carry it, with the value at `path` replaced: "1e400" and "NaN" as
    raw JSON (Infinity once parsed; no JSON at all), "HUGE" a list of 20,001 zeros."""
    m = copy.deepcopy(message)
    node = m
    for key in path[:-1]:
        node = node[key]
    if value == "HUGE":
        node[path[-1]] = [0] * 20_001
    elif value in ("1e400", "NaN"):
        node[path[-1]] = _RAW
        return json.dumps(m).replace(json.dumps(_RAW), value)
    else:
        node[path[-1]] = value
    return json.dumps(m)


def hostile_messages() -> list[tuple[str, str]]:
    """(type, text): every message type's full example with each field in turn made hostile (not `type`)."""
    out = []
    for path in sorted(EXAMPLES.glob("*.json")):
        kind = path.stem
        base = good_hello() if kind == "hello" else example(kind)
        for field in _paths(base):
            if field != ("type",):
                out.extend((kind, _text(base, field, value)) for value in HOSTILE)
    return out


# The two values of finding 1 that froze every page for good on the previous main.
FREEZERS = [json.dumps(good_hello(streams=[None, None])),
            json.dumps(good_hello(calibration={**example("hello")["calibration"], "created_unix_s": 1e300})),
            json.dumps({**example("config"), "calibration": {**example("config")["calibration"], "created_unix_s": 1e300},
                        "device": None})]


def _finite(value) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, list):
        return all(_finite(v) for v in value)
    return True


SCHEMA = json.loads((ROOT / "protocol" / "v1" / "messages.schema.json").read_text())
VALIDATORS: dict = {}


def refused_by_schema(text: str) -> bool:
    """What the page must refuse of a JSON text: off the schema, or holding a non-finite number (not JSON:
    False, the page says "not JSON" instead)."""
    try:
        message = json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    except ValueError:
        return False
    kind = message.get("type")
    if kind not in VALIDATORS:
        VALIDATORS[kind] = jsonschema.Draft202012Validator({"$defs": SCHEMA["$defs"], "$ref": f"#/$defs/{kind}"})
    return not _finite(message) or not VALIDATORS[kind].is_valid(message)


class WireServer:
    """The dashboard's files (the gateway's own static routes) and a /ws that sends a good hello, then good
    samples at 100 Hz, and whatever text `send` is given, on its own event loop in a thread."""

    def __init__(self) -> None:
        self.clients: set = set()
        self.ready = threading.Event()
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_until_complete, args=(self._main(),), daemon=True)
        self.thread.start()
        assert self.ready.wait(timeout_s(10)), "the test server did not start"

    async def _main(self) -> None:
        self._stop = asyncio.Event()

        def files(connection, request):
            path = request.path.split("?")[0]
            return None if path == "/ws" else static_response(WEB_ROOT, "GET", path, request.headers)

        async with serve(self._viewer, "127.0.0.1", 0, process_request=files, max_size=None,
                         ping_interval=None) as server:  # (a page busy with a flood answers pings late)
            self.port = server.sockets[0].getsockname()[1]
            self.ready.set()
            await self._stop.wait()

    async def _viewer(self, ws) -> None:
        self.clients.add(ws)
        try:
            await ws.send(json.dumps(good_hello()))
            seq = 0
            while True:
                await ws.send(json.dumps(sample(seq)))
                seq += 1
                await asyncio.sleep(0.01)
        except Exception:  # noqa: BLE001 - the page went away
            pass
        finally:
            self.clients.discard(ws)

    def send(self, texts: list[str]) -> None:
        """Every text to every page, in order, between the good samples."""
        async def _send():
            for text in texts:
                for ws in list(self.clients):
                    await ws.send(text)
                await asyncio.sleep(0)
        asyncio.run_coroutine_threadsafe(_send(), self.loop).result(timeout_s(120))

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def close(self) -> None:
        self.loop.call_soon_threadsafe(self._stop.set)
        self.thread.join(timeout_s(10))


@pytest.fixture
def wire_server():
    server = WireServer()
    yield server
    server.close()


def frames_go_on(page: Page, what: str) -> None:  # noqa: ARG001 - `what` names the step in a failure's traceback
    """The frame loop goes on (more frames drawn: a frozen page draws none) and so do the samples (more taken).
    The rate itself is the benchmark's (`python -m benchmarks dashboard`): this machine is shared."""
    page.wait_for_function("window.imuscope !== undefined", timeout=timeout_s(30) * MS)
    frames, version = page.evaluate("[window.imuscope.frameBudget().frames, window.imuscope._internals.state.sampleVersion]")
    page.wait_for_function("([f, v]) => window.imuscope.frameBudget().frames > f + 3"
                           " && window.imuscope._internals.state.sampleVersion > v + 3", arg=[frames, version],
                           timeout=timeout_s(30) * MS)


def test_a_value_that_froze_every_page_is_refused_and_the_page_goes_on(page: Page, wire_server):
    """Finding 1: a hello with streams [null, null], a calibration created 1e300 s after 1970: fps was 0 for
    good (also after a good hello). Now each is refused in plain words and the page draws on."""
    page.goto(f"{wire_server.url}/")
    frames_go_on(page, "before")
    for text in FREEZERS:
        wire_server.send([text])
        frames_go_on(page, text[:80])
    expect(page.get_by_test_id("messages")).to_contain_text("a message could not be shown (", timeout=timeout_s(5) * MS)
    wire_server.send([json.dumps(good_hello(stream="after"))])
    page.wait_for_function("window.imuscope && window.imuscope.hello().stream === 'after'", timeout=timeout_s(10) * MS)
    assert page.evaluate("window.imuscope.hello().streams.length") == 1
    frames_go_on(page, "after the good hello")


def test_every_message_type_made_hostile_over_the_websocket(page: Page, wire_server):
    """Each field of each message type's example, in turn null, a wrong type, 1e300, -1e300, 1e400, NaN,
    a list of 20,001: the frame rate stays up and samples are still shown, in the middle and after."""
    texts = [text for _, text in hostile_messages()]
    assert len(texts) > 1000
    page.goto(f"{wire_server.url}/")
    frames_go_on(page, "before")
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    for start in range(0, len(texts), 500):
        wire_server.send(texts[start:start + 500])
        frames_go_on(page, f"after message {start + 500} of {len(texts)}")
    wire_server.send([json.dumps(good_hello(stream="after"))])  # (after every hostile one: all are taken then)
    page.wait_for_function("window.imuscope && window.imuscope.hello().stream === 'after'", timeout=timeout_s(60) * MS)
    assert errors == [], errors[:3]
    # the page refused exactly what the schema refuses (jsonschema; a non-finite number counts too: JSON
    # has none, 1e400 parses to Infinity); the NaN texts are no JSON at all
    assert page.evaluate("window.imuscope._internals.state.unshown.count") == sum(map(refused_by_schema, texts))


# -- through a broker ---------------------------------------------------------------------------------------

class Publisher:
    """A client of the broker with publish rights (the gateway's login: what anybody has on a broker
    without the ACL)."""

    def __init__(self, port: int) -> None:
        self.client = paho.Client(paho.CallbackAPIVersion.VERSION2)
        self.client.username_pw_set(GATEWAY_USER, GATEWAY_PASSWORD)
        self.client.connect("127.0.0.1", port)
        self.client.loop_start()

    def publish(self, topic: str, payload: str | bytes, retain: bool = False) -> None:
        self.client.publish(f"imuscope/main/{topic}", payload, qos=1, retain=retain).wait_for_publish(timeout_s(10))

    def close(self) -> None:
        self.client.disconnect()
        self.client.loop_stop()


class SamplesFeed:
    """Good samples on the samples topic at 50 batches a second, in a thread, until closed."""

    def __init__(self, publisher: Publisher) -> None:
        self.publisher, self.stop = publisher, threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        seq = 0
        while not self.stop.wait(0.02):
            batch = [sample(seq), sample(seq + 1)]
            self.publisher.client.publish("imuscope/main/samples", json.dumps({"type": "samples", "samples": batch}))
            seq += 2

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout_s(5))


class BrokerPage:
    """A page on `/?mqtt=` of a real Mosquitto (deploy/mosquitto's configuration), a retained good hello and
    a feed of good samples; `publisher` may publish anything (the gateway's login)."""

    def __init__(self, page: Page, broker: Mosquitto, page_url: str) -> None:
        self.page, self.broker = page, broker
        self.publisher = Publisher(broker.tcp_port)
        self.publisher.publish("hello", json.dumps(good_hello(role="viewer", shared=True)), retain=True)
        self.feed: SamplesFeed | None = None
        self.start_feed()
        page.goto(f"{page_url}/?mqtt={broker.ws_url}&stream=main")

    def start_feed(self) -> None:
        self.feed = SamplesFeed(self.publisher)

    def stop_feed(self) -> None:
        self.feed.close()

    def close(self) -> None:
        self.feed.close()
        self.publisher.close()


@pytest.fixture
def broker_page(page: Page, tmp_path, wire_server):
    broker = Mosquitto(tmp_path)
    broker.start()
    view = BrokerPage(page, broker, wire_server.url)
    try:
        yield view
    finally:
        view.close()
        broker.stop()


TOPIC_OF = {"hello": "hello", "samples": "samples", "sample": "samples", "stats": "stats"}


def test_every_message_type_made_hostile_through_a_broker(broker_page):
    """The same hostile messages on the topics they belong to (and each type on the hello topic), with the
    frozen hellos retained: the frame rate stays up, and a good hello republished is taken."""
    page, publisher = broker_page.page, broker_page.publisher
    frames_go_on(page, "before")
    for text in FREEZERS[:2]:
        publisher.publish("hello", text, retain=True)
        frames_go_on(page, text[:80])
    texts = hostile_messages()
    for i, (kind, text) in enumerate(texts):
        publisher.client.publish(f"imuscope/main/{TOPIC_OF.get(kind, 'hello')}", text)
        if i % 500 == 499:
            frames_go_on(page, f"after message {i + 1} of {len(texts)} through the broker")
    frames_go_on(page, "after all")
    # (QoS 0 through a broker that queues at most 100 a client: some are dropped on the way, so no exact count;
    # the /ws test compares the page with jsonschema message by message)
    assert page.evaluate("window.imuscope._internals.state.unshown.count") > 100
    expect(page.get_by_test_id("messages")).to_contain_text("a message could not be shown (", timeout=timeout_s(5) * MS)
    # the good hello republished is taken. (The broker drops QoS 0 messages for a page whose queue is full:
    # on a loaded machine the page reads the samples slower than they come, so the feed stops first, and a
    # hello dropped all the same is published again.)
    broker_page.stop_feed()
    good = json.dumps(good_hello(role="viewer", shared=True, stream="after"))
    for _ in range(12):
        publisher.publish("hello", good, retain=True)
        try:
            page.wait_for_function("window.imuscope && window.imuscope.hello().stream === 'after'",
                                   timeout=timeout_s(5) * MS)
            break
        except PlaywrightTimeout:
            continue
    else:
        pytest.fail("the page did not take a good hello published 12 times after the hostile ones")


def test_a_brokers_hello_never_shows_the_operators_controls(broker_page):
    """Finding 11: a hello on the broker saying role "operator" showed the operator's controls."""
    page, publisher = broker_page.page, broker_page.publisher
    frames_go_on(page, "before")
    publisher.publish("hello", json.dumps(good_hello(role="operator", stream="forged")), retain=True)
    page.wait_for_function("window.imuscope && window.imuscope.hello().stream === 'forged'", timeout=timeout_s(10) * MS)
    assert page.evaluate("document.body.dataset.role") == "viewer"
    assert page.evaluate("window.imuscope.hello().role") == "viewer"
    expect(page.get_by_test_id("filter-select")).to_be_hidden()
    expect(page.get_by_test_id("shared-badge")).to_be_visible()


def test_a_stalled_subscription_says_since_when_and_a_huge_message_does_not_stall_the_page(broker_page):
    """Finding 11: after one 6.9 MB samples message the page received nothing more and still said
    "connected". The broker's profile refuses packets over 256 KiB (deploy/mosquitto/mosquitto.conf): the
    publisher of a huge one is dropped, the page goes on. A subscription that stops delivering says
    "no data from the broker since HH:MM:SS" and the page connects afresh."""
    page = broker_page.page
    frames_go_on(page, "before")
    batch = [sample(i) for i in range(30_000)]
    huge = json.dumps({"type": "samples", "samples": batch})
    assert len(huge) > 6_900_000
    attacker = Publisher(broker_page.broker.tcp_port)
    attacker.client.publish("imuscope/main/samples", huge, qos=0)
    frames_go_on(page, "after the huge message")  # the feed's samples still arrive
    attacker.close()
    assert page.evaluate("window.imuscope.connectionState()") == "connected"
    # now nothing comes at all: the page says since when, in the overlay
    broker_page.stop_feed()
    expect(page.get_by_test_id("link-overlay")).to_contain_text("no data from the broker since",
                                                                timeout=timeout_s(15) * MS)
    assert re.search(r"since \d\d:\d\d:\d\d", page.get_by_test_id("link-overlay").text_content())
    assert page.evaluate("window.imuscope.reach().state") == "stalled"
    broker_page.start_feed()
    page.wait_for_function("window.imuscope && window.imuscope.reach().state === 'ok'", timeout=timeout_s(20) * MS)
    expect(page.get_by_test_id("link-overlay")).to_be_hidden()
