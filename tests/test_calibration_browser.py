"""The calibration panel in Debian's chromium against a real gateway: the whole flow on the
simulator's `calibrate` scenario (gyro -> six faces -> sweep -> save, the saved file checked
against the simulator's own offsets), finished steps kept across a cancel, the sweep picture
drawing every missing region, Escape and the close button's name, and the simulator saying which
steps need a real board."""

from __future__ import annotations

import base64
import json
import math
import re

import numpy as np
import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s
from gateway.sources.simulator import Simulator
from gateway.sources.simulated import simulator_for

pytestmark = pytest.mark.browser

RUN = "window.imuscope.calibrationRun()"


def open_panel(page: Page, url: str) -> None:
    page.goto(url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * 1000)
    page.get_by_test_id("calibration-toggle").click()
    expect(page.get_by_test_id("calibration-panel")).to_be_visible()


def result_text(page: Page, step: str) -> str:
    return " ".join(page.locator(f'[data-testid="calibration-results"] dd[data-step="{step}"]').all_inner_texts())


def test_the_whole_calibration_on_the_calibrate_scenario_is_saved_with_the_simulators_offsets(
        page: Page, gateway_process, tmp_path):
    # The scenario loops (~90 s: flat, six faces, sweep): a page that comes up late on a busy machine
    # misses faces and gets them on the next loop, so the waits allow two loops.
    loop_ms = timeout_s(95) * 1000
    path = tmp_path / "cal.json"
    g = gateway_process("--source", "sim:calibrate@100", "--calibration", str(path))
    open_panel(page, g.http_url)
    expect(page.get_by_test_id("calibration-unavailable")).to_be_hidden()  # this scenario can do every step
    # a log of what the panel showed, every 100 ms, read back at the end
    page.evaluate("""() => { window.__calLog = []; setInterval(() => {
        const c = window.imuscope._internals.state.cal, cloud = window.imuscope._internals.calibration.cloud;
        window.__calLog.push({ state: c.state, step: c.step, progress: c.progress,
            gaps: c.quality ? c.quality.gaps_pct : null, missing: window.imuscope._internals.state.calMissingCount,
            patches: cloud ? cloud.patches : null, radius: c.radius,
            faces: [...document.querySelectorAll('[data-testid^="calibration-face-"]')].map((e) => e.dataset.state).join(','),
            gapsText: document.querySelector('[data-testid="calibration-result"]').textContent }); }, 100); }""")
    page.get_by_test_id("calibrate-all").click()
    # gyro finished: its offsets shown in numbers, and the six-face picture with +z to hold next (or done)
    expect(page.get_by_test_id("calibration-results")).to_contain_text("°/s", timeout=timeout_s(20) * 1000)
    expect(page.get_by_test_id("calibration-faces")).to_be_visible(timeout=timeout_s(10) * 1000)
    expect(page.get_by_test_id("calibration-run")).to_have_text("accelerometer step running")
    page.wait_for_function("""() => document.querySelectorAll(
        '[data-testid^="calibration-face-"][data-state="done"]').length >= 3""", timeout=loop_ms)
    expect(page.locator('[data-testid^="calibration-face-"][data-state="done"]').first).to_contain_text("✓")
    expect(page.locator('[data-testid^="calibration-face-"][data-state="next"]')).to_have_count(1)
    # the sweep: Finish offered, the four live figures, then done on its own
    expect(page.get_by_test_id("calibrate-finish")).to_be_visible(timeout=2 * loop_ms)
    expect(page.get_by_test_id("calibration-result")).to_contain_text("variance", timeout=timeout_s(20) * 1000)
    for word in ("gaps", "wobble", "fit error", "field"):
        expect(page.get_by_test_id("calibration-result")).to_contain_text(word)
    expect(page.get_by_test_id("calibration-cloud")).to_be_visible()
    page.wait_for_function(f"{RUN}.state === 'done'", timeout=loop_ms)
    run_text = page.get_by_test_id("calibration-run").inner_text()
    assert run_text == "finished: save or discard" and "done: done" not in run_text
    assert "save to keep them" in page.get_by_test_id("calibration-message").inner_text()
    log = page.evaluate("window.__calLog")
    sweep = [e for e in log if e["step"] == "mag" and e["gaps"] is not None]
    assert len(sweep) > 50
    gaps, progress = [e["gaps"] for e in sweep], [e["progress"] for e in sweep]
    assert all(b <= a for a, b in zip(gaps, gaps[1:])), f"gaps went backwards: {gaps}"
    assert all(b >= a - 1e-9 for a, b in zip(progress, progress[1:])), f"progress went backwards: {progress}"
    assert gaps[0] >= 50 and gaps[-1] <= 10
    # the picture draws exactly the regions the figure counts (the frame after a message may lag one)
    drawn = [e for e in sweep if e["patches"] is not None]
    agree = [e for e in drawn if e["patches"] == e["missing"] == round(e["gaps"]) and f"gaps {round(e['gaps'])} %" in e["gapsText"]]
    assert len(agree) >= 0.8 * len(drawn), drawn[:20]
    assert any(e["patches"] >= 30 for e in agree)
    # the sphere drawn is the one the gateway's field_uT gives (the same name on both sides)
    assert sweep[-1]["radius"] == pytest.approx(50.0, rel=0.05)
    # every result in words and numbers with units, before saving
    assert "m/s²" in result_text(page, "accel")
    mag_text = result_text(page, "mag")
    for word in ("µT", "gaps", "variance", "wobble", "fit error"):
        assert word in mag_text
    page.get_by_test_id("calibrate-save").click()
    expect(page.get_by_test_id("calibration-saved")).to_have_text(f"saved to {path}", timeout=timeout_s(10) * 1000)
    expect(page.get_by_test_id("calibration-state")).to_contain_text("gyro ✓ accel ✓ mag ✓", timeout=timeout_s(10) * 1000)
    saved = json.loads(path.read_text())
    sim = simulator_for("calibrate", 100.0)  # what the source runs (its default seed): its true constants
    assert np.allclose(saved["gyro_offset_radps"], sim.gyro_offset_radps, atol=1e-3)
    assert np.allclose(saved["accel"]["offset_mps2"], sim.accel_offset_mps2, atol=0.02)
    # the scenario's magnetometer has iron (seed 1: |h| = 34 uT) and the sweep recovers it: measured 0.03 uT
    # off here, within 0.07 uT for seeds 1-3 fed sample by sample; 0.5 as tests/test_live_calibration_session.py
    assert np.linalg.norm(sim.mag_hard_iron_uT) > 20
    assert np.allclose(saved["mag"]["hard_iron_uT"], sim.mag_hard_iron_uT, atol=0.5)
    assert saved["mag"]["field_uT"] == pytest.approx(50.0, rel=0.02)


def test_a_finished_gyro_is_kept_when_the_next_step_is_cancelled_and_escape_closes_the_panel(
        page: Page, gateway_process, tmp_path):
    path = tmp_path / "cal.json"
    g = gateway_process("--source", "sim:rest@100", "--calibration", str(path))
    open_panel(page, g.http_url)
    # the simulator says plainly which steps need a real board
    note = page.get_by_test_id("calibration-unavailable")
    expect(note).to_be_visible()
    expect(note).to_contain_text("accelerometer needs a real board (or --source sim:calibrate)")
    expect(note).to_contain_text("magnetometer needs a real board")
    page.get_by_test_id("calibrate-gyro").click()
    page.wait_for_function(f"{RUN}.state === 'done'", timeout=timeout_s(20) * 1000)
    expect(page.get_by_test_id("calibration-results")).to_contain_text("gyro offsets")
    page.get_by_test_id("calibrate-accel").click()
    page.wait_for_function(f"{RUN}.state === 'running' && {RUN}.step === 'accel'", timeout=timeout_s(10) * 1000)
    expect(page.get_by_test_id("calibration-faces")).to_be_visible()
    # the board lies +z up: that face is next, or already counted (a face counts as soon as it is still)
    expect(page.get_by_test_id("calibration-face-+z")).to_have_attribute("data-state", re.compile(r"^(next|done)$"))
    page.get_by_test_id("calibrate-cancel").click()
    expect(page.get_by_test_id("calibration-message")).to_contain_text("kept (not saved yet): gyro",
                                                                        timeout=timeout_s(10) * 1000)
    expect(page.get_by_test_id("calibration-results")).to_contain_text("°/s")
    page.get_by_test_id("calibrate-save").click()
    expect(page.get_by_test_id("calibration-saved")).to_have_text(f"saved to {path}", timeout=timeout_s(10) * 1000)
    saved = json.loads(path.read_text())
    sim = Simulator("rest", rate_hz=100.0, seed=1)
    assert np.allclose(saved["gyro_offset_radps"], sim.gyro_offset_radps, atol=1e-3)
    assert "accel" not in saved or saved["accel"] is None
    # a sweep that cannot be fitted: Finish says what to do, and the sweep goes on
    page.get_by_test_id("calibrate-mag").click()
    expect(page.get_by_test_id("calibrate-finish")).to_be_visible(timeout=timeout_s(10) * 1000)
    page.get_by_test_id("calibrate-finish").click()
    message = page.get_by_test_id("calibration-message")
    expect(message).to_contain_text("cannot finish yet", timeout=timeout_s(10) * 1000)
    expect(message).to_contain_text("turn the board through every orientation")
    expect(page.get_by_test_id("calibration-run")).to_have_text("magnetometer step running")
    page.get_by_test_id("calibrate-cancel").click()
    expect(page.get_by_test_id("calibrate-finish")).to_be_hidden(timeout=timeout_s(10) * 1000)
    # accessibility: the close button has a name; Escape closes the panel and gives focus back
    expect(page.get_by_role("button", name="close calibration")).to_be_visible()
    page.keyboard.press("Escape")
    expect(page.get_by_test_id("calibration-panel")).to_be_hidden()
    expect(page.get_by_test_id("calibration-toggle")).to_be_focused()
    page.get_by_test_id("calibration-toggle").click()
    page.get_by_role("button", name="close calibration").click()
    expect(page.get_by_test_id("calibration-panel")).to_be_hidden()


def _red_pixels(page: Page, png: bytes) -> int:
    return page.evaluate("""async (b64) => {
        const img = new Image(); img.src = 'data:image/png;base64,' + b64; await img.decode();
        const c = document.createElement('canvas'); c.width = img.width; c.height = img.height;
        const ctx = c.getContext('2d'); ctx.drawImage(img, 0, 0);
        const d = ctx.getImageData(0, 0, c.width, c.height).data; let n = 0;
        for (let i = 0; i < d.length; i += 4) if (d[i] > 110 && d[i] > 2 * d[i + 1] && d[i] > 2 * d[i + 2]) n++;
        return n; }""", base64.b64encode(png).decode())


def test_the_sweep_picture_draws_every_missing_region_also_on_the_far_side(page: Page, gateway_process):
    g = gateway_process("--source", "sim:rest@100")
    open_panel(page, g.http_url)
    # directions on the far side of the sphere from the camera (sensor frame: the view's camera sits
    # at (2.6, -2.6, 1.6)), as a sweep message carries them
    cam = np.array([2.6, -2.6, 1.6]) / np.linalg.norm([2.6, -2.6, 1.6])
    rng = np.random.default_rng(1)
    far = []
    while len(far) < 30:
        d = rng.standard_normal(3)
        d /= np.linalg.norm(d)
        if d @ cam < math.cos(math.radians(130)):
            far.append([round(float(v), 4) for v in d])
    msg = {"type": "calibration", "state": "running", "step": "mag", "progress": 0.3, "message": "",
           "quality": {"gaps_pct": 30.0, "spread_pct": 1.0, "wobble_pct": 2.0, "fit_error_pct": 1.0, "field_uT": 50.0},
           "summary": None, "missing": far, "points": [[50.0 * v for v in d] for d in far[:3]], "field_uT": 50.0}
    page.evaluate("(m) => window.imuscope._internals.connection.handleMessage(m)", msg)
    canvas = page.get_by_test_id("calibration-cloud")
    expect(canvas).to_be_visible(timeout=timeout_s(10) * 1000)
    page.wait_for_function("window.imuscope && window.imuscope._internals.calibration.cloud.patches === 30", timeout=timeout_s(10) * 1000)
    expect(page.get_by_test_id("calibration-result")).to_contain_text("gaps 30 %")
    with_patches = _red_pixels(page, canvas.screenshot())
    msg["missing"], msg["quality"]["gaps_pct"] = [], 0.0
    page.evaluate("(m) => window.imuscope._internals.connection.handleMessage(m)", msg)
    page.wait_for_function("window.imuscope && window.imuscope._internals.calibration.cloud.patches === 0", timeout=timeout_s(10) * 1000)
    without = _red_pixels(page, canvas.screenshot())
    # 30 regions of 100 on the far side: far more red than the axes alone (about 1 % of the canvas each
    # patch's share of the view); the old opaque inner sphere hid them all
    assert with_patches - without > 1500, (with_patches, without)


def test_two_simulated_streams_save_to_a_device_file_each(page: Page, gateway_process, tmp_path, monkeypatch):
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path))
    g = gateway_process("--source", "sim:rest@100", "--source", "sim:rest@100")
    page.goto(g.http_url + "/?stream=sim-2")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * 1000)
    page.get_by_test_id("calibration-toggle").click()
    page.get_by_test_id("calibrate-gyro").click()
    page.wait_for_function(f"{RUN}.state === 'done'", timeout=timeout_s(20) * 1000)
    page.get_by_test_id("calibrate-save").click()
    target = tmp_path / "calibration" / "sim-2.json"
    expect(page.get_by_test_id("calibration-saved")).to_have_text(f"saved to {target}", timeout=timeout_s(10) * 1000)
    assert json.loads(target.read_text())["device"] == "sim-2"
    assert not (tmp_path / "calibration" / "sim.json").exists()  # the other stream's file is untouched
    expect(page.get_by_test_id("calibration-details")).to_contain_text("device sim-2", timeout=timeout_s(10) * 1000)


def test_a_step_closed_with_escape_shows_in_the_top_bar_and_finished_means_save(page: Page, gateway_process, tmp_path):
    """A running step stays in sight with the panel closed; finished, the header says 'not saved yet'
    and save is the primary button; saved, the header is the saved calibration's."""
    path = tmp_path / "cal.json"
    g = gateway_process("--source", "sim:calibrate@100", "--calibration", str(path))
    open_panel(page, g.http_url)
    toggle = page.get_by_test_id("calibration-toggle")
    page.get_by_test_id("calibrate-gyro").click()
    page.wait_for_function(f"{RUN}.state === 'running'", timeout=timeout_s(10) * 1000)
    page.keyboard.press("Escape")
    expect(page.get_by_test_id("calibration-panel")).to_be_hidden()
    expect(toggle).to_have_attribute("data-calibration", "running")
    expect(toggle).to_have_attribute("aria-label", re.compile(r"^calibration: gyro step running, \d+ %$"))
    expect(toggle).to_have_text("calibration")  # (its text stays: the top bar does not move)
    page.screenshot(path=str(tmp_path / "calibration-running-closed.png"))
    expect(toggle).to_have_attribute("data-calibration", "unsaved", timeout=timeout_s(60) * 1000)
    expect(toggle).to_have_attribute("aria-label", "calibration: finished, not saved: gyro")
    toggle.click()
    # finished is calibrated for this run (applied at once), not "uncalibrated" until a save
    expect(page.get_by_test_id("calibration-state")).to_have_text(re.compile(r"^calibrated \(not saved yet\): gyro ✓ accel ✗ mag ✗$"))
    expect(page.get_by_test_id("calibration-state")).to_have_attribute("data-calibrated", "true")
    expect(page.get_by_test_id("calibration-applied")).to_have_text(re.compile(
        r"^applied to this run: device sim-calibrate, made \d{4}-\d\d-\d\d \d\d:\d\d UTC: gyro \(not saved yet: gyro\)$"))
    expect(page.get_by_test_id("calibrate-save")).to_have_class(re.compile(r"\bprimary\b"))
    page.screenshot(path=str(tmp_path / "calibration-finished.png"))
    page.get_by_test_id("calibrate-save").click()
    expect(page.get_by_test_id("calibration-saved")).to_have_text(f"saved to {path}", timeout=timeout_s(10) * 1000)
    expect(page.get_by_test_id("calibration-state")).to_contain_text("gyro ✓", timeout=timeout_s(10) * 1000)
    expect(page.get_by_test_id("calibration-state")).to_have_attribute("data-unsaved", "false")
    expect(page.get_by_test_id("calibrate-save")).not_to_have_class(re.compile(r"\bprimary\b"))
    expect(toggle).to_have_attribute("data-calibration", "idle")


SIZES = [(1280, 800), (1024, 640), (390, 844)]
# the board flat and still for 1.2 s of sample time (the 1 s the rest detector's window needs, and some)
FLAT_FOR_A_WHILE = """() => { const s = window.imuscope.latest(), a = s.accel_mps2, g = s.gyro_radps;
    const flat = a[2] > 9.3 && Math.hypot(a[0], a[1]) < 1.5 && Math.hypot(...g) < 0.1;
    window.__flatSince = flat ? (window.__flatSince ?? s.t) : null;
    return flat && s.t - window.__flatSince >= 1.2; }"""


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_the_accelerometer_step_as_a_person_uses_it(page: Page, gateway_process, tmp_path, size):
    """Finding 5: the face the board lies on when the step starts counts at once; the instruction names
    the face the board is on and the next missing one; each face is a drawing of the board in its pose;
    the panel takes the focus and gives it back; Escape leaves the running step in the top bar and the
    bar's button brings the panel back; finished, the header says calibrated and save is primary."""
    loop_ms = timeout_s(95) * 1000
    path = tmp_path / "cal.json"
    page.set_viewport_size({"width": size[0], "height": size[1]})
    g = gateway_process("--source", "sim:calibrate@100", "--calibration", str(path))
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * 1000)
    toggle = page.get_by_test_id("calibration-toggle")
    toggle.focus()
    page.keyboard.press("Enter")
    panel = page.get_by_test_id("calibration-panel")
    expect(panel).to_be_visible()
    expect(page.get_by_test_id("calibrate-gyro")).to_be_focused()  # the focus went into the panel
    # every face a drawing of the board in that pose, six different ones
    drawings = page.locator('[data-testid^="calibration-face-"] svg[role="img"]')
    expect(drawings).to_have_count(6)
    assert len(set(drawings.evaluate_all("(els) => els.map((e) => e.innerHTML)"))) == 6
    assert drawings.first.get_attribute("aria-label") == "+z up: board flat, components up"
    # the board lies flat and still (the scenario's start, or its flat +z hold): start the step there
    page.evaluate("""() => { window.__faces = null; const st = window.imuscope._internals.state;
        const look = () => { if (st.cal.state === 'running' && st.cal.step === 'accel' && st.cal.faces) {
            window.__faces = [...st.cal.faces.done]; } else requestAnimationFrame(look); }; look(); }""")
    page.wait_for_function(FLAT_FOR_A_WHILE, timeout=loop_ms, polling=50)
    page.get_by_test_id("calibrate-accel").click()
    page.wait_for_function("window.__faces !== null", timeout=timeout_s(10) * 1000)
    assert page.evaluate("window.__faces") == ["+z"], "the face the board lay on at the start did not count at once"
    expect(page.get_by_test_id("calibration-face-+z")).to_have_attribute("data-state", "done")
    expect(page.get_by_test_id("calibration-face-+z")).to_contain_text("✓")
    message = page.get_by_test_id("calibration-message")
    expect(message).to_contain_text("+z up is done; turn it to -z up")
    page.screenshot(path=str(tmp_path / f"calibration-accel-start-{size[0]}x{size[1]}.png"))
    # Escape: the panel closes, the focus goes back, the running step shows in the top bar
    page.keyboard.press("Escape")
    expect(panel).to_be_hidden()
    expect(toggle).to_be_focused()
    expect(toggle).to_have_attribute("data-calibration", "running")
    expect(toggle).to_have_attribute("aria-label", re.compile(r"^calibration: accelerometer step running, \d+ %$"))
    page.screenshot(path=str(tmp_path / f"calibration-running-closed-{size[0]}x{size[1]}.png"))
    toggle.click()  # the bar's button brings the panel back, the focus on what can be done now
    expect(panel).to_be_visible()
    expect(page.get_by_test_id("calibrate-cancel")).to_be_focused()
    # the instruction follows the face the board is on: on a face still missing, "hold it still there"
    page.wait_for_function(f"""() => {{ const c = window.imuscope._internals.state.cal;
        return c.faces && c.faces.on && !c.faces.done.includes(c.faces.on) && {RUN}.state === 'running'; }}""",
                           timeout=timeout_s(30) * 1000)
    on = page.evaluate("window.imuscope._internals.state.cal.faces.on")
    expect(message).to_contain_text(re.compile(rf"{re.escape(on)} up \([^)]+\): hold it still there|{re.escape(on)} up is done"))
    expect(page.get_by_test_id(f"calibration-face-{on}")).to_have_attribute("data-on", "true", timeout=timeout_s(2) * 1000)
    page.screenshot(path=str(tmp_path / f"calibration-on-face-{size[0]}x{size[1]}.png"))
    # finished: calibrated for this run, save the primary button
    page.wait_for_function(f"{RUN}.state === 'done'", timeout=loop_ms)
    state = page.get_by_test_id("calibration-state")
    expect(state).to_have_text("calibrated (not saved yet): gyro ✗ accel ✓ mag ✗", timeout=timeout_s(5) * 1000)
    expect(page.get_by_test_id("calibrate-save")).to_have_class(re.compile(r"\bprimary\b"))
    assert page.evaluate("window.imuscope.config().calibration.accel") is True
    page.screenshot(path=str(tmp_path / f"calibration-accel-finished-{size[0]}x{size[1]}.png"))
    page.get_by_test_id("calibrate-save").click()
    expect(page.get_by_test_id("calibration-saved")).to_have_text(f"saved to {path}", timeout=timeout_s(10) * 1000)
    expect(state).to_have_text("gyro ✗ accel ✓ mag ✗")
    assert json.loads(path.read_text())["accel"]["offset_mps2"]
    box = panel.bounding_box()
    assert box["x"] >= 0 and box["x"] + box["width"] <= size[0] + 0.5, box
