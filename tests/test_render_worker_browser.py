"""The 3D view draws in its render worker (web/src/render-worker.js): what the worker drew is what the
page holds (board, ghost, labels), its pixels show the board, and where the worker cannot run the page
draws the view itself. Debian's chromium via Playwright against a real gateway."""

import base64

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s

pytestmark = pytest.mark.browser
MS = 1000

# True once the picture in the canvas shows the page's board, ghost and labels (the page's model is
# frozen: the stream is stopped first; with the ghost shown the page asks for a picture every frame).
DRAWN_EQUALS_MODEL_JS = """() => {
  const m = window.imuscope, d = m.drawnView();
  const near = (a, b) => (a === null && b === null) || (a !== null && b !== null && a.every((v, i) => Math.abs(v - b[i]) < 1e-9));
  const labels = m._internals.ghost.labels();
  return d.ready && d.shown_id > 0 && near(d.board_q, m.boardQuaternion()) && near(d.ghost_q, m.ghostQuaternion())
    && d.labels.main === labels.main && d.labels.ghost === labels.ghost;
}"""

# Pixels of a screenshot whose colour is near the UNO's PCB blue (#0f6aa6, lit: a wide tolerance),
# decoded by the browser's own PNG decoder.
BLUE_PIXELS_JS = """async (b64) => {
  const img = new Image(); img.src = 'data:image/png;base64,' + b64; await img.decode();
  const c = document.createElement('canvas'); c.width = img.width; c.height = img.height;
  const ctx = c.getContext('2d'); ctx.drawImage(img, 0, 0);
  const d = ctx.getImageData(0, 0, c.width, c.height).data; let n = 0;
  for (let i = 0; i < d.length; i += 4) if (d[i + 2] > 90 && d[i + 2] > d[i] + 50 && d[i + 2] > d[i + 1] + 10) n++;
  return n / (d.length / 4); }"""


def open_dashboard(page: Page, url: str) -> list[str]:
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    page.wait_for_function("window.imuscope && window.imuscope.samplesReceived() > 20", timeout=timeout_s(15) * MS)
    return errors


def blue_share(page: Page) -> float:
    return page.evaluate(BLUE_PIXELS_JS, base64.b64encode(page.get_by_test_id("view3d").screenshot()).decode())


def test_the_worker_draws_the_board_ghost_and_labels_the_page_holds(page: Page, gateway_process):
    g = gateway_process("--source", "sim:motion@100", "--filter", "vqf")
    errors = open_dashboard(page, g.http_url + "/")
    page.wait_for_function("window.imuscope && window.imuscope.drawnView().ready", timeout=timeout_s(10) * MS)
    report = page.evaluate("window.imuscope.drawnView()")
    assert report["mode"] == "worker"
    assert report["software"] is True and report["render_scale"] == 0.5  # SwiftShader here
    page.wait_for_function("window.imuscope && window.imuscope.drawnView().frames > 10", timeout=timeout_s(10) * MS)
    page.evaluate("window.imuscope.setCompare('gyro')")
    page.wait_for_function("window.imuscope && window.imuscope.ghostQuaternion() !== null", timeout=timeout_s(10) * MS)
    page.wait_for_function("(() => { const d = window.imuscope.drawnView(); return d.ghost_q !== null"
                           " && d.labels.ghost === 'compare: gyro (ghost)' && d.labels.main === 'live: vqf'; })()",
                           timeout=timeout_s(10) * MS)
    page.evaluate("window.imuscope.disconnect()")  # the page's model stops changing
    page.wait_for_function(DRAWN_EQUALS_MODEL_JS, timeout=timeout_s(10) * MS)
    # the board laid flat in the page's model (the motion may have turned it edge-on by now) is drawn so
    page.evaluate("(() => { const m = window.imuscope._internals; m.board.quaternion.identity(); m.view.invalidate(); })()")
    page.wait_for_function(f"({DRAWN_EQUALS_MODEL_JS})() && window.imuscope.drawnView().board_q[0] === 1",
                           timeout=timeout_s(10) * MS)
    # and the canvas the worker owns shows it: the UNO's blue covers part of the view
    assert blue_share(page) > 0.01
    assert not errors


def test_in_the_page_when_asked_or_when_the_worker_cannot_run(page: Page, gateway_process):
    g = gateway_process("--source", "sim:motion@100")
    errors = open_dashboard(page, g.http_url + "/?render=page")
    report = page.evaluate("window.imuscope.drawnView()")
    assert report["mode"] == "page" and report["ready"]
    page.wait_for_function("window.imuscope && window.imuscope.drawnView().frames > 10", timeout=timeout_s(10) * MS)
    assert blue_share(page) > 0.01
    assert not errors


def test_a_worker_that_does_not_load_leaves_the_view_to_the_page(page: Page, gateway_process):
    g = gateway_process("--source", "sim:motion@100")
    page.route("**/src/render-worker.js", lambda route: route.fulfill(status=404, body="not here"))
    warnings = []
    page.on("console", lambda m: warnings.append(m.text) if m.type == "warning" else None)
    errors = open_dashboard(page, g.http_url + "/")
    page.wait_for_function("window.imuscope && window.imuscope.drawnView().mode === 'page' && window.imuscope.drawnView().frames > 10",
                           timeout=timeout_s(10) * MS)
    assert any("the 3D view draws in the page" in w for w in warnings)
    view = page.get_by_test_id("view3d")
    expect(view).to_have_count(1)  # the fresh canvas replaced the transferred one
    expect(view).to_have_attribute("role", "img")
    assert "3D view" in view.get_attribute("aria-label")
    assert blue_share(page) > 0.01
    # the orbit controls moved to the fresh canvas: a drag turns the view
    before = page.evaluate("window.imuscope._internals.view.camera.position.toArray()")
    box = view.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] / 2 + 120, box["y"] + box["height"] / 2, steps=6)
    page.mouse.up()
    page.wait_for_function("(b) => window.imuscope._internals.view.camera.position.toArray().some((v, i) => Math.abs(v - b[i]) > 1)",
                           arg=before, timeout=timeout_s(5) * MS)
    assert not errors
