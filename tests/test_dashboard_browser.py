"""The dashboard in a real browser (Debian's chromium via Playwright) against a real gateway."""

import base64
import math
import os
import re
import socket
import threading
import tty

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s

pytestmark = pytest.mark.browser


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def readout_quaternion(page: Page) -> list[float]:
    return [float(v) for v in page.get_by_test_id("quaternion").inner_text().split()]


def canvas_shot(page: Page) -> bytes:
    return page.locator("canvas").first.screenshot()


def distinct_colours(page: Page, png: bytes) -> int:
    """Colours in a screenshot, decoded by the browser's own PNG decoder (a 2D canvas)."""
    return page.evaluate("""async (b64) => {
        const img = new Image(); img.src = 'data:image/png;base64,' + b64; await img.decode();
        const c = document.createElement('canvas'); c.width = img.width; c.height = img.height;
        const ctx = c.getContext('2d'); ctx.drawImage(img, 0, 0);
        const d = ctx.getImageData(0, 0, c.width, c.height).data; const seen = new Set();
        for (let i = 0; i < d.length; i += 4) seen.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
        return seen.size; }""", base64.b64encode(png).decode())


def changed_pixels(page: Page, a: bytes, b: bytes) -> float:
    """The share of pixels that differ between two screenshots of the same size (browser-decoded)."""
    return page.evaluate("""async ([a, b]) => {
        const load = async (b64) => { const img = new Image(); img.src = 'data:image/png;base64,' + b64;
            await img.decode(); const c = document.createElement('canvas'); c.width = img.width;
            c.height = img.height; const ctx = c.getContext('2d'); ctx.drawImage(img, 0, 0);
            return ctx.getImageData(0, 0, c.width, c.height).data; };
        const [x, y] = [await load(a), await load(b)];
        if (x.length !== y.length) return 1;
        let n = 0;
        for (let i = 0; i < x.length; i += 4)
            if (Math.abs(x[i] - y[i]) + Math.abs(x[i + 1] - y[i + 1]) + Math.abs(x[i + 2] - y[i + 2]) > 24) n++;
        return n / (x.length / 4); }""", [base64.b64encode(a).decode(), base64.b64encode(b).decode()])


@pytest.fixture
def pty_line_source():
    master, slave = os.openpty()
    tty.setraw(slave)
    yield master, os.ttyname(slave)
    for fd in (master, slave):
        try:
            os.close(fd)
        except OSError:
            pass


def test_page_connects_renders_and_follows_the_stream(page: Page, gateway_process):
    g = gateway_process("--source", "sim:motion@100")
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * 1000)
    page.wait_for_function("window.imuscope && window.imuscope.samplesReceived() > 150", timeout=timeout_s(15) * 1000)
    # the 3D canvas is not blank: a board, a grid and axes give many colours
    assert distinct_colours(page, canvas_shot(page)) > 50
    # the readout follows the stream: a unit quaternion that changes while the board moves
    first = readout_quaternion(page)
    page.wait_for_timeout(1500)
    second = readout_quaternion(page)
    assert math.sqrt(sum(v * v for v in first)) == pytest.approx(1.0, abs=2e-3)
    assert first != second
    rate = float(page.get_by_test_id("rate").inner_text())
    assert rate == pytest.approx(100.0, rel=0.2)
    assert page.evaluate("window.imuscope.fps()") > 0
    assert "sim" in page.get_by_test_id("source").inner_text()
    assert not errors


def test_a_sent_quaternion_turns_the_rendered_board(page: Page, gateway_process, pty_line_source):
    master, path = pty_line_source
    g = gateway_process("--source", f"serial:{path}")
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * 1000)

    # the board streams its newest line at 50 Hz (as a real one does): a single line would go stale
    # after 1 s ("no data since ..." and the readouts show "—"), which a busy machine reaches
    newest, stop = [b""], threading.Event()

    def stream():
        while not stop.wait(0.02):
            if newest[0]:
                os.write(master, newest[0])
    writer = threading.Thread(target=stream, daemon=True)
    writer.start()
    try:
        _turn_and_look(page, newest)
    finally:
        stop.set()
        writer.join(timeout=5)


def _turn_and_look(page: Page, newest: list) -> None:
    def show(line: bytes, expected):
        newest[0] = line
        # drawn by the render worker (its own copy of the board) and in the canvas: the picture of the
        # newest pose the page sent, at the view's size now (the page's layout settles as the first
        # messages arrive)
        page.wait_for_function(
            "e => { const d = window.imuscope.drawnView(), c = document.querySelector('[data-testid=view3d]');"
            " return d.sent_id > 0 && d.shown_id === d.sent_id && d.picture_size[0] === Math.floor(c.clientWidth * d.render_scale)"
            " && d.picture_size[1] === Math.floor(c.clientHeight * d.render_scale)"
            " && d.board_q.every((v, i) => Math.abs(v - e[i]) < 1e-3); }", arg=expected, timeout=timeout_s(10) * 1000)
        return canvas_shot(page)

    flat = show(b"1.00 0.00 0.00 0.00\r\n", [1.0, 0.0, 0.0, 0.0])
    expect(page.get_by_test_id("quaternion")).to_have_text("1.0000 0.0000 0.0000 0.0000")
    s = math.sqrt(0.5)
    turned = show(b"0.71 0.00 0.00 0.71\r\n", [s, 0.0, 0.0, s])  # 90 deg about Up
    expect(page.get_by_test_id("quaternion")).to_have_text(f"{s:.4f} 0.0000 0.0000 {s:.4f}")
    euler = page.get_by_test_id("euler").inner_text()
    assert "90" in euler
    back = show(b"1.00 0.00 0.00 0.00\r\n", [1.0, 0.0, 0.0, 0.0])
    turned_vs_flat, back_vs_flat = changed_pixels(page, flat, turned), changed_pixels(page, flat, back)
    print(f"changed pixels: turned {turned_vs_flat:.4f}, back {back_vs_flat:.4f}")
    assert turned_vs_flat > 0.01  # a quarter turn of the board moves many pixels
    assert back_vs_flat < turned_vs_flat / 5  # and turning it back gives the first picture again


def test_it_reconnects_by_itself_when_the_gateway_restarts(page: Page, gateway_process):
    port = free_port()
    g = gateway_process("--source", "sim", port=port)
    page.goto(g.http_url + "/")
    connection = page.get_by_test_id("connection")
    expect(connection).to_have_text("connected", timeout=timeout_s(15) * 1000)
    g.stop()
    expect(connection).not_to_have_text("connected", timeout=timeout_s(10) * 1000)
    before = page.evaluate("window.imuscope.samplesReceived()")
    gateway_process("--source", "sim", port=port)
    expect(connection).to_have_text("connected", timeout=timeout_s(20) * 1000)
    page.wait_for_function(f"window.imuscope && window.imuscope.samplesReceived() > {before} + 50", timeout=timeout_s(10) * 1000)


def test_link_counters_show_on_the_dashboard(page: Page, gateway_process, pty_line_source):
    from gateway.decoders import serial_protocol as p
    from test_serial_link import BOOT, INFO_WIRE, sample_frame
    master, path = pty_line_source
    g = gateway_process("--source", f"serial:{path}")
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * 1000)
    frames = [p.encode(sample_frame(i, 5000 * i)) for i in range(100) if i != 50]  # frame 50 lost
    os.write(master, b"noise" + BOOT + INFO_WIRE + b"".join(frames))
    expect(page.get_by_test_id("link")).to_have_text(
        "protocol_v1: frames 100 · crc errors 0 · resyncs 1 · gaps 1 (1 lost)", timeout=timeout_s(10) * 1000)
    expect(page.get_by_test_id("dropped")).to_have_text("1")


@pytest.mark.external
def test_the_real_firmware_in_the_simulator_reaches_the_dashboard(page: Page, gateway_process):
    g = gateway_process("--source", "firmware-sim:motion")
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(20) * 1000)
    expect(page.get_by_test_id("source")).to_contain_text("simulated UNO")
    page.wait_for_function("window.imuscope && window.imuscope.samplesReceived() > 400", timeout=timeout_s(20) * 1000)
    expect(page.get_by_test_id("link")).to_contain_text("protocol_v1: frames")
    assert float(page.get_by_test_id("rate").inner_text()) == pytest.approx(200.0, rel=0.2)
    assert page.evaluate("window.imuscope.droppedSamples()") == 0


def test_a_shared_viewer_sees_a_read_only_dashboard_with_full_charts_at_once(page: Page, gateway_process):
    g = gateway_process("--source", "sim:motion@100", "--share", "--host", "127.0.0.1")
    viewer_link = g.wait_for_line("viewer link").split("): ", 1)[1].strip()
    page.wait_for_timeout(3000)  # the stream has been running: a late joiner
    page.goto(viewer_link)
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * 1000)
    expect(page.get_by_test_id("shared-badge")).to_be_visible()
    expect(page.get_by_test_id("tare")).to_be_hidden()
    expect(page.get_by_test_id("filter-select")).to_be_hidden()
    # the history message filled the charts before many live samples arrived
    filled = page.evaluate("window.imuscope._internals.state.ring.count")
    live = page.evaluate("window.imuscope.samplesReceived()")
    assert filled > 100 and filled > live
    assert page.evaluate("window.imuscope.droppedSamples()") == 0


def test_without_a_token_a_shared_gateway_sends_the_page_no_data(page: Page, gateway_process):
    g = gateway_process("--source", "sim", "--share", "--host", "127.0.0.1")
    g.wait_for_line("viewer link")
    # this machine without a token is the operator; a guessed token is refused
    page.goto(g.http_url + "/?token=guess")
    # (the page's modules load after the 3D view's first picture: then 2 s for any data to come)
    page.wait_for_function("window.imuscope !== undefined", timeout=timeout_s(30) * 1000)
    page.wait_for_timeout(2000)
    assert page.evaluate("window.imuscope.samplesReceived()") == 0
    expect(page.get_by_test_id("connection")).not_to_have_text("connected")


def test_filters_are_switched_and_compared_live_from_the_page(page: Page, gateway_process):
    g = gateway_process("--source", "sim:motion@100")
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * 1000)
    page.get_by_test_id("filter-select").select_option("complementary")
    expect(page.get_by_test_id("filter")).to_have_text("complementary", timeout=timeout_s(10) * 1000)
    assert page.evaluate("window.imuscope.ghostQuaternion()") is None
    page.get_by_test_id("compare-select").select_option("gyro")
    page.wait_for_function("window.imuscope && window.imuscope.ghostQuaternion() !== null", timeout=timeout_s(10) * 1000)
    expect(page.get_by_test_id("chart-compare")).to_be_visible()
    page.wait_for_function("window.imuscope && window.imuscope.compareAngle() !== null", timeout=timeout_s(10) * 1000)
    ghost = page.evaluate("window.imuscope.ghostQuaternion()")
    assert abs(sum(v * v for v in ghost) - 1) < 1e-3
    expect(page.get_by_test_id("health")).to_contain_text("compass")  # the heading chip (9D / 6D in words)
    page.get_by_test_id("compare-select").select_option("none")
    page.wait_for_function("window.imuscope && window.imuscope.ghostQuaternion() === null", timeout=timeout_s(10) * 1000)


def test_calibration_from_the_page_shows_progress_and_the_sweep_cloud(page: Page, gateway_process, tmp_path):
    g = gateway_process("--source", "sim:motion@100", "--calibration", str(tmp_path / "cal.json"))
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * 1000)
    page.get_by_test_id("calibration-toggle").click()
    expect(page.get_by_test_id("calibration-panel")).to_be_visible()
    expect(page.get_by_test_id("calibration-state")).to_contain_text("uncalibrated")
    page.get_by_test_id("calibrate-mag").click()
    expect(page.get_by_test_id("calibration-message")).to_contain_text("magnetometer", timeout=timeout_s(10) * 1000)
    page.wait_for_function("window.imuscope && window.imuscope.calibrationPoints() > 10", timeout=timeout_s(30) * 1000)
    expect(page.get_by_test_id("calibration-cloud")).to_be_visible()
    page.get_by_test_id("calibrate-cancel").click()


def test_several_streams_can_be_picked_and_seen_side_by_side(page: Page, gateway_process):
    g = gateway_process("--source", "a=sim:rest", "--source", "b=sim:motion")
    page.goto(g.http_url + "/?stream=b")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * 1000)
    expect(page.get_by_test_id("stream-picker")).to_be_visible()
    expect(page.get_by_test_id("source")).to_contain_text("motion")
    page.get_by_test_id("stream-select").select_option("a")
    expect(page.get_by_test_id("source")).to_contain_text("rest", timeout=timeout_s(15) * 1000)
    page.get_by_test_id("side-by-side").click()
    page.wait_for_url(re.compile(r"/side-by-side\.html\?streams=a(,|%2C)b$"), timeout=timeout_s(10) * 1000)
    assert page.locator("iframe").count() == 0  # one page (test_side_by_side_browser.py has the rest)
    for name, scenario in (("a", "rest"), ("b", "motion")):
        view = page.get_by_test_id(f"stream-view-{name}")
        expect(view.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(20) * 1000)
        expect(view.get_by_test_id("source")).to_contain_text(scenario)


def test_the_3d_view_and_charts_fill_the_page_without_a_timeline(page: Page, gateway_process):
    """A hidden replay timeline is no grid item: the main area must still get the free height."""
    g = gateway_process("--source", "sim")
    page.set_viewport_size({"width": 1280, "height": 800})
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * 1000)
    main = page.evaluate("document.querySelector('main.layout').getBoundingClientRect().height")
    footer = page.evaluate("document.querySelector('footer.readouts').getBoundingClientRect().height")
    assert main > 0.6 * 800 and footer < 0.2 * 800, (main, footer)


def test_hiding_the_charts_asks_the_gateway_for_the_orientation_alone(page: Page, gateway_process):
    g = gateway_process("--source", "sim:motion@100")
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * 1000)
    page.wait_for_function("Number.isFinite(window.imuscope._internals.state.accel[0])", timeout=timeout_s(10) * 1000)
    page.get_by_test_id("charts-toggle").click()
    expect(page.locator("#charts")).to_be_hidden()
    assert "fields=q" in page.url
    # the new connection's samples carry no sensor fields, and the board still moves
    page.wait_for_function("window.imuscope && window.imuscope._internals.connection.url.includes('fields=q')"
                           " && Number.isNaN(window.imuscope._internals.state.accel[0])", timeout=timeout_s(10) * 1000)
    before = page.evaluate("window.imuscope.samplesReceived()")
    page.wait_for_function(f"window.imuscope && window.imuscope.samplesReceived() > {before} + 50", timeout=timeout_s(10) * 1000)
    expect(page.get_by_test_id("connection")).to_have_text("connected")
    page.get_by_test_id("charts-toggle").click()
    expect(page.locator("#charts")).to_be_visible()
    assert "fields=q" not in page.url
    page.wait_for_function("Number.isFinite(window.imuscope._internals.state.accel[0])", timeout=timeout_s(10) * 1000)
