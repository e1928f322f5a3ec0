"""What the dashboard says about its link, in a real browser (Debian's chromium via Playwright) against a
real gateway: the gateway gone (the view dimmed, stale readouts cleared, "unreachable since ..., retrying"),
a wrong or expired token (said once, no retrying, no operator controls), the sample rate apart from the
replay's speed and steady from the first readout, plain toasts that replace each other, the viewer count."""

import re

import pytest
from playwright.sync_api import Page, expect
from websockets.sync.client import connect

from gateway.outputs.csv_recording import CsvRecorder
from gateway.sources.simulator import Simulator

from conftest import free_port, timeout_s

pytestmark = pytest.mark.browser
MS = 1000


def open_connected(page: Page, url: str) -> list[str]:
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    return errors


def ws_attempts(page: Page) -> list[str]:
    """The WebSocket connections the page opens (or tries to), from now on."""
    seen: list[str] = []
    page.on("websocket", lambda ws: seen.append(ws.url))
    return seen


def test_a_gone_gateway_dims_the_view_clears_stale_readouts_and_says_since_when(page: Page, gateway_process):
    port = free_port()
    g = gateway_process("--source", "sim:motion@100", port=port)
    errors = open_connected(page, g.http_url + "/")
    page.wait_for_function("window.imuscope && window.imuscope.samplesReceived() > 100", timeout=timeout_s(15) * MS)
    expect(page.get_by_test_id("health")).not_to_have_text("—", timeout=timeout_s(10) * MS)
    overlay = page.get_by_test_id("link-overlay")
    expect(overlay).to_be_hidden()
    g.stop()
    expect(overlay).to_be_visible(timeout=timeout_s(10) * MS)
    # (a stop on purpose: the gateway closed the socket with 1001, so the page says so; a crash is "unreachable")
    expect(overlay).to_contain_text(re.compile(r"^the gateway was stopped at \d\d:\d\d:\d\d; retrying"))
    connection = page.get_by_test_id("connection")
    expect(connection).to_have_attribute("data-state", "unreachable")
    expect(connection).not_to_have_text("connected")
    # nothing stale stays on show: orientation, rate, source state, health chips
    for testid in ("quaternion", "euler", "rate", "source-state", "health"):
        expect(page.get_by_test_id(testid)).to_have_text("—")
    expect(page.locator("body")).to_have_attribute("data-link", "unreachable")
    assert page.evaluate("getComputedStyle(document.querySelector('.readouts')).opacity") < "1"
    # it keeps retrying, and comes back by itself
    gateway_process("--source", "sim:motion@100", port=port)
    expect(connection).to_have_text("connected", timeout=timeout_s(20) * MS)
    expect(overlay).to_be_hidden()
    expect(page.get_by_test_id("quaternion")).not_to_have_text("—", timeout=timeout_s(10) * MS)
    expect(page.locator("body")).to_have_attribute("data-link", "ok")
    assert errors == []


def test_a_wrong_token_says_the_link_is_invalid_and_stops_retrying(page: Page, gateway_process):
    g = gateway_process("--source", "sim", "--share", "--host", "127.0.0.1")
    g.wait_for_line("viewer link")
    attempts = ws_attempts(page)
    page.goto(g.http_url + "/?token=guess")
    overlay = page.get_by_test_id("link-overlay")
    expect(overlay).to_have_text(re.compile("this link is invalid or has expired"), timeout=timeout_s(15) * MS)
    expect(page.get_by_test_id("connection")).to_have_attribute("data-state", "invalid")
    expect(page.get_by_test_id("tare")).to_be_hidden()
    expect(page.get_by_test_id("record-toggle")).to_be_hidden()
    assert "retrying" not in overlay.inner_text()
    tries = len(attempts)
    assert tries >= 1
    # the old code retried after 0.5, 1, 2 s: twice that long brings no further attempt
    page.wait_for_timeout(4000)
    assert len(attempts) == tries
    assert page.evaluate("window.imuscope.samplesReceived()") == 0


def test_a_rotated_viewer_token_expires_the_viewers_link(page: Page, gateway_process):
    g = gateway_process("--source", "sim", "--share", "--host", "127.0.0.1")
    viewer_link = g.wait_for_line("viewer link").split("): ", 1)[1].strip()
    operator_link = g.wait_for_line("operator link").split("): ", 1)[1].strip()
    open_connected(page, viewer_link)
    operator_ws = operator_link.replace("http://", "ws://").replace("/?", "/ws?")
    with connect(operator_ws, open_timeout=timeout_s(10)) as op:
        op.recv(timeout=timeout_s(10))  # hello
        op.send('{"type": "rotate_viewer_token"}')
        while True:
            msg = op.recv(timeout=timeout_s(10))
            if '"ack"' in msg and "rotate_viewer_token" in msg:
                break
    expect(page.get_by_test_id("link-overlay")).to_have_text(
        re.compile("the operator made a new viewer link: this one no longer works"), timeout=timeout_s(15) * MS)
    expect(page.get_by_test_id("connection")).to_have_attribute("data-state", "invalid")


def test_the_rate_is_steady_from_the_first_readout_after_a_late_join(page: Page, gateway_process):
    g = gateway_process("--source", "sim:motion@100")
    g.wait_for_line("dashboard")
    page.wait_for_timeout(2500)  # the stream has been running: the page joins late and gets a history
    # every value the rate readout ever shows, from the page's first frame
    page.add_init_script("""
        window.__rates = [];
        new MutationObserver(() => {
            const el = document.querySelector('[data-testid="rate"]');
            if (el) window.__rates.push(el.textContent);
        }).observe(document, { subtree: true, childList: true, characterData: true });
    """)
    open_connected(page, g.http_url + "/")
    page.wait_for_function("window.imuscope && window.imuscope.samplesReceived() > 200", timeout=timeout_s(15) * MS)
    page.wait_for_function("Number.isFinite(window.imuscope.sampleRate())", timeout=timeout_s(10) * MS)
    expect(page.get_by_test_id("rate")).not_to_have_text("—", timeout=timeout_s(10) * MS)
    texts = page.evaluate("window.__rates")
    shown = [float(v) for v in texts if v != "—"]
    assert shown, texts  # (written only when the shown text changes: a steady rate writes few)
    assert all(80 <= v <= 120 for v in shown), shown


def write_recording(path, seconds: float, rate_hz: float = 100.0):
    with CsvRecorder(path) as rec:
        for s in Simulator("motion", rate_hz, seed=3).samples(seconds):
            rec.write(s, None)
    return path


def test_a_replay_at_twice_the_speed_shows_the_sample_rate_and_the_speed_apart(page: Page, gateway_process, tmp_path):
    path = write_recording(tmp_path / "session.csv", 60.0)
    g = gateway_process("--source", f"replay:{path}")
    open_connected(page, g.http_url + "/")
    source = page.get_by_test_id("source")  # the speed is in the source line, and there alone
    expect(source).to_have_text("replay of session.csv at 1×", timeout=timeout_s(10) * MS)
    page.get_by_test_id("timeline-speed").select_option("2")
    expect(source).to_have_text("replay of session.csv at 2×", timeout=timeout_s(10) * MS)
    page.wait_for_function("window.imuscope && window.imuscope.timeline() && window.imuscope.timeline().speed === 2",
                           timeout=timeout_s(10) * MS)
    received = page.evaluate("window.imuscope.samplesReceived()")
    page.wait_for_function(f"window.imuscope && window.imuscope.samplesReceived() > {received} + 300", timeout=timeout_s(15) * MS)
    assert float(page.get_by_test_id("rate").inner_text()) == pytest.approx(100.0, rel=0.15)
    # a live source has no playback speed
    live = gateway_process("--source", "sim:motion@100")
    open_connected(page, live.http_url + "/")
    expect(source).not_to_contain_text("×", timeout=timeout_s(10) * MS)


def test_toasts_are_plain_words_replace_each_other_and_stay_few(page: Page, gateway_process):
    g = gateway_process("--source", "sim:motion@100")
    open_connected(page, g.http_url + "/")
    toasts = page.get_by_test_id("messages")
    page.evaluate("window.imuscope.tare()")
    expect(toasts).to_contain_text("heading zeroed", timeout=timeout_s(10) * MS)
    text = toasts.inner_text()
    assert "tare" not in text and "ok" not in text.split()
    for _ in range(4):
        page.evaluate("window.imuscope.tare()")
        page.evaluate("window.imuscope.untare()")
    expect(toasts).to_contain_text("heading back to magnetic north", timeout=timeout_s(10) * MS)
    # one toast per kind: the heading's replaced, never stacked
    expect(toasts.locator(".msg", has_text="heading")).to_have_count(1)
    # a refused request: plain words, no protocol names; it stays longer than an info toast
    page.evaluate("window.imuscope._internals.connection.send({type: 'set_filter', name: 'nope'})")
    error = toasts.locator(".msg-error")
    expect(error).to_have_count(1, timeout=timeout_s(10) * MS)
    assert "bad-value" not in error.inner_text() and "set_filter" not in error.inner_text()
    for i in range(8):  # many different notes: never more than the limit at once
        page.evaluate(f"window.imuscope._internals.state.note('info', 'note {i}')")
    count = toasts.locator(".msg").count()
    assert 1 <= count <= 3
    # an error outlasts an info toast of the same age (6 s old: the info one is gone, the error stays)
    page.evaluate("""() => { const st = window.imuscope._internals.state; st.messages.length = 0;
        st.note('info', 'an old info'); st.note('error', 'an old error');
        for (const m of st.messages) m.atMs -= 6000; }""")
    expect(toasts.locator(".msg")).to_have_text(["an old error"], timeout=timeout_s(5) * MS)


def test_the_operator_sees_how_many_watch(page: Page, gateway_process):
    g = gateway_process("--source", "sim", "--share", "--host", "127.0.0.1")
    viewer_link = g.wait_for_line("viewer link").split("): ", 1)[1].strip()
    operator_link = g.wait_for_line("operator link").split("): ", 1)[1].strip()
    open_connected(page, operator_link)
    watching = page.get_by_test_id("viewers")
    expect(watching).to_be_visible()
    expect(watching).to_have_text("0", timeout=timeout_s(10) * MS)
    viewer = page.context.new_page()
    open_connected(viewer, viewer_link)
    expect(watching).to_have_text("1", timeout=timeout_s(10) * MS)
    expect(viewer.get_by_test_id("viewers")).to_be_hidden()
    viewer.close()
    expect(watching).to_have_text("0", timeout=timeout_s(10) * MS)
