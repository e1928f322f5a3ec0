"""The first screen a newcomer sees, in a real browser (Debian's chromium) against a real gateway, at
1280x800, 1024x640 and 390x844 with screenshots (tmp dir): health that tells the truth (issue 20,
finding 1): calm at rest within 5 s, no chip asking for what the scenario cannot do, no jargon, the
gyro bias in °/s, a push shown under every filter."""

import re

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s

pytestmark = [pytest.mark.browser, pytest.mark.slow]

MS = 1000
SIZES = [(1280, 800), (1024, 640), (390, 844)]
# words that ask the user to do something: no chip may carry one (hover titles explain instead)
INSTRUCTIONS = re.compile(r"\b(turn|hold|move|rotate|wave|shake|tilt the|put)\b", re.I)
JARGON = re.compile(r"\b(9D|6D|tare|untare|rad/s)\b")


@pytest.fixture
def fresh_config(tmp_path, monkeypatch):
    """A config directory of the test's own: no stored calibration of any device."""
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path / "config"))
    return tmp_path / "config"


def log_health(page: Page) -> None:
    """From now on window.__health holds [ms, text, [warn chips], [info chips]] per change."""
    page.evaluate("""() => {
      const el = document.querySelector('[data-testid="health"]');
      const snap = () => [performance.now(), el.textContent,
        [...el.querySelectorAll('.chip-warn')].map((c) => c.textContent),
        [...el.querySelectorAll('.chip-info')].map((c) => c.textContent)];
      window.__health = [snap()];
      new MutationObserver(() => window.__health.push(snap()))
        .observe(el, { childList: true, subtree: true, characterData: true });
    }""")


def chip_titles(page: Page) -> dict[str, str]:
    return page.evaluate("""() => Object.fromEntries([...document.querySelectorAll('[data-testid="health"] .chip')]
        .map((c) => [c.textContent, c.title]))""")


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_at_rest_the_first_screen_is_calm_within_5_s_in_plain_words(page: Page, gateway_process, fresh_config,
                                                                     tmp_path, size):
    page.set_viewport_size({"width": size[0], "height": size[1]})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    g = gateway_process("--source", "sim:rest@100")  # the default filter (vqf), no calibration stored
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    log_health(page)
    page.wait_for_function("window.imuscope && window.imuscope.latest() && window.imuscope.latest().t >= 5.0",
                           timeout=timeout_s(20) * MS)
    health = page.get_by_test_id("health")
    # by 5 s of the gateway's run: a trusted heading, at rest, nothing to warn about or wait for
    expect(health).to_contain_text("compass heading", timeout=timeout_s(2) * MS)
    expect(health).to_contain_text("at rest", timeout=timeout_s(2) * MS)
    page.screenshot(path=str(tmp_path / f"rest-{size[0]}x{size[1]}.png"))
    calm_from = page.evaluate("performance.now()")
    page.wait_for_function("window.imuscope && window.imuscope.latest().t >= 9.0", timeout=timeout_s(10) * MS)
    log = page.evaluate("window.__health")
    after = [entry for entry in log if entry[0] >= calm_from] + [log[-1]]
    assert all(not warn and not info for _, _, warn, info in after), after
    for _, text, _, _ in log:  # from the first sample on: no instruction, no jargon
        assert not INSTRUCTIONS.search(text), text
        assert not JARGON.search(text), text
    text = health.inner_text()
    assert re.search(r"gyro bias -?\d+\.\d\d -?\d+\.\d\d -?\d+\.\d\d °/s", text), text
    titles = chip_titles(page)
    assert "9D" in titles["compass heading"]  # the term explained where it is shown
    assert all(len(t) > 20 for t in titles.values()), titles
    # the rest of the first screen: no jargon either (the controls' words)
    assert page.get_by_test_id("tare").inner_text() == "zero heading" or size[0] <= 760
    assert errors == []


@pytest.mark.parametrize("filter_name", ["vqf", "complementary"])
def test_pushes_show_under_every_filter(page: Page, gateway_process, fresh_config, tmp_path, filter_name):
    # VQF never sets an accelerometer reading aside: the push is the gateway's own reading of the norm
    g = gateway_process("--source", "sim:bumps@400", "--filter", filter_name)
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    log_health(page)
    page.wait_for_function("window.__health.some(([, t]) => t.includes('pushed'))", timeout=timeout_s(30) * MS)
    page.screenshot(path=str(tmp_path / f"bumps-{filter_name}.png"))
    page.wait_for_function("window.__health.some(([, t]) => !t.includes('pushed'))"
                           " && window.__health.filter(([, t]) => t.includes('pushed')).length >= 1",
                           timeout=timeout_s(20) * MS)
    pushed = [w for _, _, warns, _ in page.evaluate("window.__health") for w in warns if "pushed" in w]
    assert pushed and all(w in ("pushed: accel ≠ g", "pushed: tilt from gyro") for w in pushed), pushed
    assert page.get_by_test_id("health").get_attribute("data-pushed") in ("true", "false")


def saved_calibration(device: str):
    from gateway.calibration import store
    from gateway.calibration.apply import Calibration
    cal = Calibration(device=device, created_unix_s=1798110000.0)  # 2026-12-24 11:00 UTC
    cal.set_gyro_offset((0.01, 0.02, 0.03))
    return store.save(cal)


def test_a_calibration_saved_on_sim_calibrate_is_not_applied_to_sim(page: Page, gateway_process, fresh_config,
                                                                    tmp_path):
    # finding 2: a calibration belongs to its device; each simulator scenario is one
    saved_calibration("sim-calibrate")
    g = gateway_process("--source", "sim:rest@100")
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    assert page.evaluate("window.imuscope.config().calibration") is None
    page.get_by_test_id("calibration-toggle").click()
    applied = page.get_by_test_id("calibration-applied")
    expect(applied).to_have_text("applied to this run: none (no saved calibration of this device)")
    expect(page.get_by_test_id("calibration-use")).to_be_hidden()
    page.screenshot(path=str(tmp_path / "sim-rest-uncalibrated.png"))


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_the_panel_says_which_calibration_applies_and_offers_none_for_this_run(page: Page, gateway_process,
                                                                               fresh_config, tmp_path, size):
    path = saved_calibration("sim-calibrate")
    page.set_viewport_size({"width": size[0], "height": size[1]})
    g = gateway_process("--source", "sim:calibrate@100")
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    toggle = page.get_by_test_id("calibration-toggle")
    assert "device sim-calibrate, saved 2026-12-24 11:00 UTC: gyro" in toggle.get_attribute("title")
    toggle.click()
    applied = page.get_by_test_id("calibration-applied")
    expect(applied).to_have_text("applied to this run: device sim-calibrate, saved 2026-12-24 11:00 UTC: gyro")
    use = page.get_by_test_id("calibration-use")
    expect(use).to_have_text("none for this run")
    page.screenshot(path=str(tmp_path / f"calibration-applied-{size[0]}x{size[1]}.png"))
    use.click()
    expect(applied).to_have_text("applied to this run: none (the saved calibration of device sim-calibrate "
                                 "from 2026-12-24 11:00 UTC is kept)", timeout=timeout_s(5) * MS)
    page.wait_for_function("window.imuscope && window.imuscope.config().calibration === null", timeout=timeout_s(5) * MS)
    expect(page.get_by_test_id("calibration-state")).to_have_text("uncalibrated")
    expect(page.get_by_test_id("messages")).to_contain_text("no calibration for this run")
    assert path.exists()  # the file is kept
    page.screenshot(path=str(tmp_path / f"calibration-none-{size[0]}x{size[1]}.png"))
    expect(use).to_have_text("use the saved one")
    use.click()
    expect(applied).to_contain_text("device sim-calibrate", timeout=timeout_s(5) * MS)
    page.wait_for_function("window.imuscope && window.imuscope.config().calibration !== null", timeout=timeout_s(5) * MS)
    # the panel fits the viewport across
    box = page.get_by_test_id("calibration-panel").bounding_box()
    assert box["x"] >= 0 and box["x"] + box["width"] <= size[0] + 0.5, box


# --- finding 3, 4: a layout that does not move -------------------------------------------------------

LAYOUT_JS = """() => {
  const r = (sel) => { const e = document.querySelector(sel); const b = e.getBoundingClientRect();
    return [Math.round(b.top), Math.round(b.height)]; };
  const canvas = document.createElement('canvas').getContext('2d');
  const selects = [...document.querySelectorAll('.topbar select')].filter((s) => s.offsetParent).map((s) => {
    const cs = getComputedStyle(s);
    canvas.font = `${cs.fontSize} ${cs.fontFamily}`;
    const text = s.selectedOptions[0] ? s.selectedOptions[0].textContent : '';
    // room for the text: the box less its padding, border and the arrow (~20 px)
    const room = s.clientWidth - parseFloat(cs.paddingLeft) - parseFloat(cs.paddingRight) - 20;
    return { id: s.dataset.testid, text, fits: canvas.measureText(text).width <= room };
  });
  return { topbar: r('.topbar'), readouts: r('.readouts'), view: r('#view3d'), charts: r('#charts'), selects,
           scrollWidth: document.documentElement.scrollWidth };
}"""


def layout(page: Page) -> dict:
    return page.evaluate(LAYOUT_JS)


@pytest.mark.parametrize("size", SIZES[:2], ids=[f"{w}x{h}" for w, h in SIZES[:2]])
def test_nothing_moves_when_recording_starts_the_source_changes_or_the_health_grows(page: Page, gateway_process,
                                                                                   fresh_config, tmp_path, size):
    page.set_viewport_size({"width": size[0], "height": size[1]})
    g = gateway_process("--source", "sim:rest@100", "--recordings-dir", str(tmp_path / "recordings"))
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    page.wait_for_function("window.imuscope && window.imuscope.latest() !== null", timeout=timeout_s(10) * MS)
    page.wait_for_timeout(300)
    before = layout(page)
    assert all(s["fits"] for s in before["selects"]), before["selects"]  # each select shows its choice whole
    assert before["scrollWidth"] <= size[0]
    page.get_by_test_id("record-toggle").click()
    page.wait_for_function("window.imuscope && window.imuscope.recording().state === 'running'", timeout=timeout_s(10) * MS)
    page.wait_for_function("window.imuscope && window.imuscope.recording().rows > 50", timeout=timeout_s(10) * MS)
    page.screenshot(path=str(tmp_path / f"recording-{size[0]}x{size[1]}.png"))
    during = layout(page)
    page.get_by_test_id("record-toggle").click()
    page.wait_for_function("window.imuscope && window.imuscope.recording().state === 'stopped'", timeout=timeout_s(10) * MS)
    after = layout(page)
    # the source changes: a long description (a replay of a recording with a long name)
    page.evaluate("""() => window.imuscope._internals.connection.handleMessage({type: 'status', state: 'connected',
        detail: 'replay of /a/very/long/path/to/some/recording/made/yesterday/afternoon.csv at 1x', t: 1})""")
    # the longest health: every chip of both filters
    flags = {"mode": "9D", "heading": "disturbed", "accel_rejected": True, "mag_disturbed": True, "at_rest": True,
             "warming_up": False, "pushed": True}
    # (the live samples would put their own health back at once: the page stops reading them first;
    # the socket stays open, so the link stays "connected")
    page.evaluate("""(f) => { const c = window.imuscope._internals.connection;
        c.ws.onmessage = null;
        c.handleMessage({type: 'config', filter: {name: 'vqf', params: {}}, compare: {name: 'complementary', params: {}},
                         calibration: null, device: null});
        const t = window.imuscope.latest().t + 0.01;
        c.handleMessage({type: 'sample', seq: window.imuscope.lastSeq() + 1, t, rx: Date.now() / 1000,
                         q: {w: 1, x: 0, y: 0, z: 0}, euler_deg: {roll: 0, pitch: 0, yaw: 0}, accel_mps2: [0, 0, 9.8],
                         gyro_radps: [0, 0, 0], mag_uT: [20, 0, -40], health: f, health2: f, q2: {w: 1, x: 0, y: 0, z: 0},
                         angle_deg: 0});
        c.handleMessage({type: 'stats', rate_hz: 100, samples: 1, viewers: 1, link: {},
                         filter_health: {...f, gyro_bias_radps: [-0.0123, -0.0345, 0.0156]}, compare_health: f,
                         calibration: null}); }""", flags)
    page.wait_for_timeout(300)
    page.screenshot(path=str(tmp_path / f"longest-health-{size[0]}x{size[1]}.png"))
    grown = layout(page)
    for name, state in (("recording", during), ("stopped", after), ("long texts", grown)):
        for part in ("topbar", "readouts", "view", "charts"):
            assert state[part] == before[part], (name, part, state[part], before[part])
        if name != "long texts":  # (that one compares with complementary: its own choice, whole)
            assert [s["text"] for s in state["selects"]] == [s["text"] for s in before["selects"]], name
        assert all(s["fits"] for s in state["selects"]), (name, state["selects"])
        assert state["scrollWidth"] <= size[0], name
    # the full health text is one hover away where the row cuts it
    assert "vs complementary" in page.get_by_test_id("health").get_attribute("title")


def test_hovering_a_chart_keeps_its_legend_on_one_line_and_its_plot_whole(page: Page, gateway_process,
                                                                          fresh_config, tmp_path):
    page.set_viewport_size({"width": 1024, "height": 640})
    g = gateway_process("--source", "sim:motion@100")
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    page.wait_for_function("window.imuscope && window.imuscope.latest() && window.imuscope.latest().t > 3", timeout=timeout_s(15) * MS)
    chart = page.get_by_test_id("chart-quat")
    head, plot = chart.locator("header"), chart.locator(".chart-plot")
    h0, p0 = head.bounding_box(), plot.bounding_box()
    box = chart.bounding_box()
    page.mouse.move(p0["x"] + p0["width"] / 2, p0["y"] + p0["height"] / 2)
    page.mouse.move(p0["x"] + p0["width"] * 0.9, p0["y"] + p0["height"] / 2, steps=5)  # near the right edge
    expect(page.get_by_test_id("cursor-quat-t")).not_to_have_text("", timeout=timeout_s(5) * MS)
    page.screenshot(path=str(tmp_path / "chart-hover-1024x640.png"))
    h1, p1 = head.bounding_box(), plot.bounding_box()
    assert h1["height"] == h0["height"] and p1 == p0, (h0, h1, p0, p1)
    t = page.get_by_test_id("cursor-quat-t").bounding_box()
    assert box["x"] <= t["x"] and t["x"] + t["width"] <= box["x"] + box["width"], (t, box)  # the time is not clipped


# --- finding 6 of the issue (sharing from the console) ------------------------------------------------

def test_the_consoles_operator_link_opens_as_the_operator_who_can_replace_the_viewer_link(
        page: Page, gateway_process, fresh_config, tmp_path):
    g = gateway_process("--source", "sim:rest@100", "--share")
    bare = g.wait_for_line("dashboard at")
    assert "needs a token" in bare  # the bare address is not offered as if it worked
    viewer_url = re.search(r"viewer link \(read-only\): (\S+)", g.wait_for_line("viewer link")).group(1)
    operator_line = g.wait_for_line("operator link")
    assert "yours" in operator_line and "keep it private" in operator_line
    operator_url = re.search(r"operator link [^:]*: (\S+)", operator_line).group(1)
    assert "token=" in operator_url and "token=" in viewer_url and operator_url != viewer_url
    # (this machine's address as the console prints it; the test's browser reaches loopback only)
    port = re.search(r":(\d+)/", operator_url).group(1)
    local = lambda url: re.sub(r"^https?://[^/]+", f"http://127.0.0.1:{port}", url)  # noqa: E731
    operator_url, viewer_url = local(operator_url), local(viewer_url)
    page.set_viewport_size({"width": 1280, "height": 800})
    page.goto(operator_url)
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    assert page.evaluate("window.imuscope.hello().role") == "operator"
    expect(page.get_by_test_id("shared-badge")).to_be_hidden()
    rotate = page.get_by_test_id("share-rotate")
    expect(rotate).to_be_visible()
    viewer = page.context.new_page()
    viewer.set_viewport_size({"width": 390, "height": 844})
    viewer.goto(viewer_url)
    expect(viewer.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    expect(viewer.get_by_test_id("shared-badge")).to_be_visible()
    expect(viewer.get_by_test_id("share-rotate")).to_be_hidden()
    rotate.click()
    toast = page.get_by_test_id("messages")
    expect(toast).to_contain_text("new viewer link: http", timeout=timeout_s(5) * MS)
    new_url = re.search(r"new viewer link: (\S+)", toast.inner_text()).group(1)
    assert new_url != viewer_url and "token=" in new_url
    page.screenshot(path=str(tmp_path / "operator-rotated-1280x800.png"))
    # the old viewer is told, not left with a bare "invalid link"
    expect(viewer.get_by_test_id("link-line")).to_have_text(
        "the operator made a new viewer link: this one no longer works, ask them for the new one",
        timeout=timeout_s(10) * MS)
    viewer.screenshot(path=str(tmp_path / "old-viewer-390x844.png"))
    viewer.goto(local(new_url))
    expect(viewer.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    assert viewer.evaluate("window.imuscope.hello().role") == "viewer"


# --- finding 9 of the issue: outages and stalls in plain view -----------------------------------------

def test_a_board_that_stops_sending_is_told_within_a_second_and_its_return_confirmed(page: Page, gateway_process,
                                                                                      fresh_config, pty_port,
                                                                                      tmp_path):
    import os
    import threading
    master, path = pty_port
    g = gateway_process("--source", f"serial:{path}")
    sending = threading.Event()
    sending.set()
    done = threading.Event()

    def board():  # fused quaternion lines at 50 Hz while `sending` is set
        import time
        while not done.is_set():
            if sending.is_set():
                os.write(master, b"0.71 0.00 0.00 0.71\r\n")
            time.sleep(0.02)

    writer = threading.Thread(target=board, daemon=True)
    writer.start()
    try:
        page.set_viewport_size({"width": 1280, "height": 800})
        page.goto(g.http_url + "/")
        expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
        page.wait_for_function("window.imuscope && window.imuscope.samplesReceived() > 50", timeout=timeout_s(15) * MS)
        page.evaluate("""() => { const o = document.querySelector('[data-testid="link-overlay"]');
          new MutationObserver(() => { if (!o.hidden && !window.__stallAt) window.__stallAt = performance.now(); })
            .observe(o, { attributes: true, childList: true, subtree: true });
          let n = -1; const tick = () => { const c = window.imuscope.samplesReceived();
            if (c !== n) { n = c; window.__lastSampleAt = performance.now(); } requestAnimationFrame(tick); };
          tick(); }""")
        sending.clear()
        overlay = page.get_by_test_id("link-overlay")
        expect(overlay).to_have_text(re.compile(r"^no data since \d\d:\d\d:\d\d"), timeout=timeout_s(5) * MS)
        delay_ms = page.evaluate("window.__stallAt - window.__lastSampleAt")
        assert 0 < delay_ms <= 1000 * timeout_s(1.3), delay_ms  # 0.8 s, plus a frame or two
        print(f"stall shown {delay_ms:.0f} ms after the last sample arrived")
        expect(page.get_by_test_id("connection")).to_have_text("stalled")  # not a green "connected"
        expect(page.get_by_test_id("quaternion")).to_have_text("—")
        page.screenshot(path=str(tmp_path / "stalled-1280x800.png"))
        sending.set()
        expect(overlay).to_be_hidden(timeout=timeout_s(5) * MS)
        expect(page.get_by_test_id("connection")).to_have_text("connected")
        expect(page.get_by_test_id("messages")).to_contain_text("reconnected", timeout=timeout_s(5) * MS)
    finally:
        done.set()
        writer.join(timeout_s(2))


def test_a_stop_is_announced_a_crash_is_not_and_retry_now_brings_it_back(page: Page, gateway_process, fresh_config,
                                                                          tmp_path):
    from conftest import free_port
    port = free_port()
    g = gateway_process("--source", "sim:rest@100", port=port)
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    overlay = page.get_by_test_id("link-overlay")
    g.stop()  # SIGTERM: a clean stop
    expect(overlay).to_contain_text(re.compile(r"^the gateway was stopped at \d\d:\d\d:\d\d; retrying in \d+ s"),
                                    timeout=timeout_s(10) * MS)
    retry = page.get_by_test_id("link-retry")
    expect(retry).to_be_visible()
    # the controls that need the gateway do nothing while it is away
    assert page.evaluate("document.querySelector('.bar-controls').inert") is True
    page.screenshot(path=str(tmp_path / "stopped-1280x800.png"))
    g2 = gateway_process("--source", "sim:rest@100", port=port)
    retry.click()
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(10) * MS)
    expect(page.get_by_test_id("messages")).to_contain_text("reconnected", timeout=timeout_s(5) * MS)
    assert page.evaluate("document.querySelector('.bar-controls').inert") is False
    g2.proc.kill()  # a crash: no close frame
    expect(overlay).to_contain_text(re.compile(r"^gateway unreachable since \d\d:\d\d:\d\d, retrying"),
                                    timeout=timeout_s(10) * MS)


# --- finding 7 of the issue: touch and phone ------------------------------------------------------------

TARGETS_JS = """() => [...document.querySelectorAll('button, select, input, a[data-testid]')]
  .filter((e) => e.offsetParent && getComputedStyle(e).visibility !== 'hidden' && !e.closest('[hidden]'))
  .map((e) => { const b = e.getBoundingClientRect();
    return { id: e.dataset.testid || e.textContent.trim().slice(0, 20), w: b.width, h: b.height }; })"""


def test_tap_targets_fit_a_finger_and_the_phone_page_never_scrolls_sideways(browser, gateway_process, fresh_config,
                                                                           tmp_path):
    g = gateway_process("--source", "sim:rest@100")
    touch = browser.new_context(viewport={"width": 390, "height": 844}, has_touch=True, is_mobile=True,
                                device_scale_factor=3)
    page = touch.new_page()
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    assert page.evaluate("matchMedia('(pointer: coarse)').matches") is True
    small = [t for t in page.evaluate(TARGETS_JS) if t["w"] < 44 or t["h"] < 44]
    assert small == [], small
    # one finger scrolls the page over the 3D view; two turn it
    assert page.evaluate("getComputedStyle(document.querySelector('[data-testid=\"view3d\"]')).touchAction") == "pan-y"
    assert page.evaluate("window.imuscope._internals.view.controls.touches.ONE") == -1
    # the longest health text: every chip of both filters (the live samples' own put back the page stops reading)
    flags = {"mode": "9D", "heading": "disturbed", "accel_rejected": True, "mag_disturbed": True, "at_rest": True,
             "warming_up": False, "pushed": True}
    page.evaluate("""(f) => { const c = window.imuscope._internals.connection; c.ws.onmessage = null;
        c.handleMessage({type: 'config', filter: {name: 'vqf', params: {}}, compare: {name: 'complementary', params: {}},
                         calibration: null, device: null});
        c.handleMessage({type: 'sample', seq: window.imuscope.lastSeq() + 1, t: window.imuscope.latest().t + 0.01,
                         rx: Date.now() / 1000, q: {w: 1, x: 0, y: 0, z: 0}, euler_deg: {roll: 0, pitch: 0, yaw: 0},
                         accel_mps2: [0, 0, 9.8], gyro_radps: [0, 0, 0], mag_uT: [20, 0, -40], health: f, health2: f,
                         q2: {w: 1, x: 0, y: 0, z: 0}, angle_deg: 0}); }""", flags)
    expect(page.get_by_test_id("health")).to_contain_text("vs complementary", timeout=timeout_s(5) * MS)
    page.screenshot(path=str(tmp_path / "phone-longest-health-390x844.png"), full_page=True)
    assert page.evaluate("document.documentElement.scrollWidth") <= 390
    touch.close()
    # with a mouse: at least 32 px high
    desk = browser.new_context(viewport={"width": 1280, "height": 800})
    page = desk.new_page()
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    low = [t for t in page.evaluate(TARGETS_JS) if t["h"] < 32]
    assert low == [], low
    page.screenshot(path=str(tmp_path / "mouse-1280x800.png"))
    desk.close()


# --- finding 10 of the issue: the keyboard ----------------------------------------------------------------

@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_tab_reaches_the_3d_view_and_the_arrow_keys_turn_it(page: Page, gateway_process, fresh_config, tmp_path,
                                                             size):
    page.set_viewport_size({"width": size[0], "height": size[1]})
    g = gateway_process("--source", "sim:rest@100")
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    for _ in range(40):  # Tab from the top of the page until the view has the focus
        page.keyboard.press("Tab")
        if page.evaluate("document.activeElement && document.activeElement.dataset.testid") == "view3d":
            break
    else:
        raise AssertionError("Tab never reached the 3D view")
    cam = "window.imuscope._internals.view.camera.position.toArray()"
    start = page.evaluate(cam)
    page.keyboard.press("ArrowLeft")
    page.keyboard.press("ArrowLeft")
    page.keyboard.press("ArrowUp")
    turned = page.evaluate(cam)
    assert max(abs(a - b) for a, b in zip(start, turned)) > 10, (start, turned)  # mm: it moved
    page.screenshot(path=str(tmp_path / f"keyboard-turned-{size[0]}x{size[1]}.png"))
    page.keyboard.press("r")
    back = page.evaluate(cam)
    assert max(abs(a - b) for a, b in zip(start, back)) < 1e-6, (start, back)
    assert page.evaluate("window.scrollY") == 0 or size[0] <= 760  # the arrows turned the view, not the page


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_the_controls_are_inert_until_the_dashboard_can_act_on_them(page: Page, gateway_process, fresh_config,
                                                                    tmp_path, size):
    """The page's modules load after the 3D view's first picture (dashboard-start.js): until then the
    buttons have no handlers, so they are dimmed and neither clickable nor focusable, not dead; and
    nothing in the bars moves when they come."""
    page.set_viewport_size({"width": size[0], "height": size[1]})
    held = []
    page.route("**/src/main.js", lambda route: held.append(route))  # (held until the test lets it go)
    g = gateway_process("--source", "sim:rest@100")
    page.goto(g.http_url + "/", wait_until="commit")
    page.wait_for_event("request", predicate=lambda r: r.url.endswith("/src/main.js"), timeout=timeout_s(15) * MS)
    page.wait_for_function("document.querySelector('.view-tools') !== null", timeout=timeout_s(5) * MS)
    inert = "() => [...document.querySelectorAll('.bar-controls, .view-tools')].map((el) => el.inert)"
    opacity = "() => getComputedStyle(document.querySelector('.bar-controls')).opacity"  # (dimmed as a whole)
    assert held and page.evaluate("window.imuscope === undefined")
    assert page.evaluate(inert) == [True, True]
    assert float(page.evaluate(opacity)) < 0.6
    page.keyboard.press("Tab")
    assert page.evaluate("document.activeElement.closest('.bar-controls, .view-tools') === null")
    boxes = """() => [...document.querySelectorAll('.bar-controls > *, .view-tools > *')].filter((el) => el.offsetParent)
        .map((el) => { const r = el.getBoundingClientRect(); return [Math.round(r.left), Math.round(r.top), Math.round(r.width)]; })"""
    before = page.evaluate(boxes)
    page.screenshot(path=str(tmp_path / f"before-the-modules-{size[0]}x{size[1]}.png"))
    held[0].continue_()
    page.wait_for_function("window.imuscope !== undefined", timeout=timeout_s(30) * MS)
    assert page.evaluate(inert) == [False, False]
    assert float(page.evaluate(opacity)) == 1.0
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    page.wait_for_function("document.querySelector('[data-testid=\"filter-select\"]').options.length > 1",
                           timeout=timeout_s(10) * MS)
    if size[0] > 760:  # (the desktop bars do not move; a phone's rows take the readouts' text as it comes)
        assert page.evaluate(boxes) == before  # the controls did not jump when their options came
    page.get_by_test_id("charts-toggle").click()
    expect(page.get_by_test_id("charts-toggle")).to_have_attribute("aria-pressed", "false")
