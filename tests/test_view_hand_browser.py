"""The 3D view answers the hand: "connecting…" over the view until its first picture, which the render
worker draws by itself (started by index.html before the page's modules load); while a drag is held the
view draws every frame, data or not, and every move gets a picture. Debian's chromium via Playwright
against a real gateway. (How fast: benchmarks/bench_view_drag.py, not here.)"""

import re

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s
from test_render_worker_browser import blue_share

pytestmark = pytest.mark.browser
MS = 1000


def test_connecting_until_the_first_picture_then_the_board(page: Page, gateway_process, tmp_path):
    g = gateway_process("--source", "sim:motion@100")
    held = []  # the render worker's script, held back so the page is seen before its first picture
    page.route("**/src/render-worker.js", lambda route: held.append(route))
    page.set_viewport_size({"width": 1280, "height": 800})
    page.goto(g.http_url + "/", wait_until="domcontentloaded")
    starting = page.get_by_test_id("view3d-starting")
    expect(starting).to_be_visible()
    expect(starting).to_have_text(re.compile("^(connecting…|drawing the 3D view…)$"))  # (the link may be up already)
    page.wait_for_function("window.imuscope !== undefined", timeout=timeout_s(30) * MS)
    # the page came up before the worker could draw: still saying so, and what it waits for
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(30) * MS)
    expect(starting).to_have_text("drawing the 3D view…")
    assert page.evaluate("window.imuscope.drawnView().first_picture_ms") is None
    page.screenshot(path=str(tmp_path / "view3d-connecting.png"))
    for _ in range(int(timeout_s(30) * 20)):  # the worker's request (handled while Playwright waits)
        if held:
            break
        page.wait_for_timeout(50)
    assert len(held) == 1, "the worker was started once, early"
    held[0].continue_()
    page.wait_for_function("window.imuscope && window.imuscope.drawnView().first_picture_ms !== null", timeout=timeout_s(60) * MS)
    expect(starting).to_be_hidden()
    assert page.evaluate("window.imuscope.drawnView().mode") == "worker"
    assert blue_share(page) > 0.01  # the board is in the picture
    page.screenshot(path=str(tmp_path / "view3d-first-picture.png"))


def test_a_held_drag_draws_every_frame_with_the_data_stopped(page: Page, gateway_process):
    g = gateway_process("--source", "sim:rest@100")
    page.set_viewport_size({"width": 1280, "height": 800})
    page.goto(g.http_url + "/")
    page.wait_for_function("window.imuscope && window.imuscope.drawnView().first_picture_ms !== null && "
                           "window.imuscope.samplesReceived() > 10", timeout=timeout_s(60) * MS)
    page.evaluate("window.imuscope.disconnect()")  # nothing moves but the hand
    view = page.get_by_test_id("view3d")
    box = view.bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.evaluate("window.imuscope._internals.view.resetDragStats()")
    sent_before = page.evaluate("window.imuscope.drawnView().sent_id")
    frames_before = page.evaluate("window.imuscope.frameBudget().frames")
    moves = 12
    for i in range(1, moves + 1):
        page.mouse.move(cx + 10 * i, cy + 3 * i)
        page.wait_for_timeout(30)  # (a hand's pace; the waits that matter are the conditions below)
    # still held, not moving: the view keeps drawing every frame
    page.wait_for_function("(n) => window.imuscope.drawnView().sent_id > n + 30", arg=sent_before, timeout=timeout_s(20) * MS)
    sent = page.evaluate("window.imuscope.drawnView().sent_id") - sent_before
    frames = page.evaluate("window.imuscope.frameBudget().frames") - frames_before
    assert sent >= frames - 2, f"{sent} poses sent in {frames} page frames while dragging"
    # every move got a picture that shows it
    page.wait_for_function("(n) => window.imuscope._internals.view.dragStats().input_to_picture_ms.length >= n",
                           arg=moves // 2, timeout=timeout_s(20) * MS)
    stats = page.evaluate("window.imuscope._internals.view.dragStats()")
    assert stats["pictures"] > 0 and stats["drag_s"] > 0
    assert all(ms > 0 for ms in stats["input_to_picture_ms"])
    page.mouse.up()
    assert page.evaluate("window.imuscope._internals.view.dragging") is False
    # let go and still: it stops asking for pictures (draw-on-change again)
    page.wait_for_function("""() => new Promise((done) => { const v = window.imuscope.drawnView().sent_id;
        setTimeout(() => done(window.imuscope.drawnView().sent_id - v <= 3), 200); })""", timeout=timeout_s(20) * MS)
