"""The dashboard with the keyboard alone (issue 20, finding 10), in a real browser (Debian's chromium)
against a real gateway, at 1280x800, 1024x640 and 390x844 with screenshots (tmp dir): Tab reaches the
3D view (the arrows turn it) and each chart (the arrows move its cursor, and what the cursor reads is
said in the chart's live region: the time, each series' value and unit); an opened panel takes the
focus and gives it back when it closes. No mouse in any of it."""

import re

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s

pytestmark = pytest.mark.browser

MS = 1000
SIZES = [(1280, 800), (1024, 640), (390, 844)]
FOCUSED = "(() => { const a = document.activeElement; return a && (a.dataset.testid || a.closest('[data-testid]')?.dataset.testid) || null; })()"


def tab_to(page: Page, testid: str, presses: int = 80) -> None:
    """Tab forward until the element with `testid` (or the one it holds) has the focus."""
    for _ in range(presses):
        page.keyboard.press("Tab")
        if page.evaluate(FOCUSED) == testid:
            return
    raise AssertionError(f"Tab never reached {testid}")


def start(page: Page, gateway_process, size, *args: str):
    page.set_viewport_size({"width": size[0], "height": size[1]})
    g = gateway_process("--source", "sim:motion@100", *args)
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    page.wait_for_function("window.imuscope && window.imuscope.latest() && window.imuscope.latest().t >= 3", timeout=timeout_s(20) * MS)
    return g


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_the_keyboard_alone_turns_the_view_and_reads_a_chart(page: Page, gateway_process, tmp_path, size):
    start(page, gateway_process, size)
    tab_to(page, "view3d")
    cam = "window.imuscope._internals.view.camera.position.toArray()"
    before = page.evaluate(cam)
    page.keyboard.press("ArrowRight")
    page.keyboard.press("ArrowDown")
    turned = page.evaluate(cam)
    assert max(abs(a - b) for a, b in zip(before, turned)) > 10, (before, turned)

    # on to the gyro chart (the quaternion, euler and accel charts come first)
    for chart in ("chart-quat", "chart-euler", "chart-accel", "chart-gyro"):
        tab_to(page, chart, presses=3 if chart != "chart-quat" else 80)
    said = page.get_by_test_id("chart-gyro-said")
    expect(said).to_have_attribute("aria-live", "polite")
    page.keyboard.press("End")  # the newest sample
    expect(said).to_have_text(re.compile(r"^gyro at \d+\.\d{3} s: x -?\d+\.\d+ °/s, y -?\d+\.\d+ °/s, z -?\d+\.\d+ °/s$"))
    newest = page.evaluate("window.imuscope.cursorValues('gyro')")
    for _ in range(5):
        page.keyboard.press("ArrowLeft")
    back = page.evaluate("window.imuscope.cursorValues('gyro')")
    assert back is not None and 0.3 < newest["t_s"] - back["t_s"] < 0.7, (newest, back)  # 5 steps of 1 % of 10 s
    text = said.text_content()
    assert text.startswith(f"gyro at {back['t_s']:.3f} s: "), (text, back)
    # the words are the cursor's values (the page reads °/s: the wire's rad/s times 180/pi)
    words = dict(re.findall(r"([xyz]) (-?\d+\.\d+) °/s", text))
    for axis in "xyz":
        assert float(words[axis]) == pytest.approx(back["values"][f"g{axis}"], abs=0.06), (words, back)
    # the cursor is every chart's (synced): the quaternion chart's shows the same time
    assert page.evaluate("window.imuscope.cursorValues('quat')")["t_s"] == pytest.approx(back["t_s"], abs=0.02)
    page.keyboard.press("Shift+ArrowLeft")  # a tenth of the window
    further = page.evaluate("window.imuscope.cursorValues('gyro')")
    assert 0.8 < back["t_s"] - further["t_s"] < 1.2, (back, further)
    page.screenshot(path=str(tmp_path / f"keyboard-chart-{size[0]}x{size[1]}.png"))
    page.keyboard.press("Escape")
    assert page.evaluate("window.imuscope.cursorValues('gyro')") is None
    expect(said).to_have_text("")


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_an_opened_panel_takes_the_focus_and_gives_it_back(page: Page, gateway_process, tmp_path, size):
    """The recordings and the object panels (on a phone the object panel is a sheet at the screen's foot)."""
    start(page, gateway_process, size, "--recordings-dir", str(tmp_path / "rec"))
    for toggle, panel, close_by in (("recordings-toggle", "recordings-panel", "Escape"),
                                    ("object-toggle", "object-panel", "Escape"),
                                    ("recordings-toggle", "recordings-panel", "button"),
                                    ("object-toggle", "object-panel", "button")):
        tab_to(page, toggle)
        page.keyboard.press("Enter")
        expect(page.get_by_test_id(panel)).to_be_visible()
        assert page.evaluate(f"document.querySelector('[data-testid=\"{panel}\"]').contains(document.activeElement)"), \
            f"{panel}: the focus stayed outside ({page.evaluate(FOCUSED)})"
        page.screenshot(path=str(tmp_path / f"{panel}-focused-{size[0]}x{size[1]}.png"))
        if close_by == "Escape":
            page.keyboard.press("Escape")
        else:  # its close button, by Tab and Enter
            close = "recordings-close" if panel == "recordings-panel" else "object-close"
            page.evaluate(f"document.querySelector('[data-testid=\"{close}\"]').focus()")
            page.keyboard.press("Enter")
        expect(page.get_by_test_id(panel)).to_be_hidden()
        assert page.evaluate(FOCUSED) == toggle, f"{panel} closed: the focus is on {page.evaluate(FOCUSED)}"
        page.keyboard.press("Shift+Tab")  # (the focus goes on from the toggle, not from the page's top)
        page.keyboard.press("Tab")
        assert page.evaluate(FOCUSED) == toggle


@pytest.mark.external  # simavr
def test_the_device_panel_takes_the_focus_and_gives_it_back(page: Page, gateway_process, tmp_path):
    page.set_viewport_size({"width": 1024, "height": 640})
    g = gateway_process("--source", "firmware-sim:rest", "--filter", "complementary")
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    expect(page.get_by_test_id("device-toggle")).to_be_visible(timeout=timeout_s(30) * MS)
    tab_to(page, "device-toggle")
    page.keyboard.press("Enter")
    expect(page.get_by_test_id("device-panel")).to_be_visible()
    page.wait_for_function("document.querySelector('[data-testid=\"device-panel\"]').contains(document.activeElement)")
    # the full scales read as the rest of the page writes them
    expect(page.get_by_test_id("device-accel-select").locator("option:checked")).to_have_text(re.compile(r"^±\d+ g$"))
    expect(page.get_by_test_id("device-gyro-select").locator("option:checked")).to_have_text(re.compile(r"^±\d+ °/s$"))
    page.screenshot(path=str(tmp_path / "device-panel-focused.png"))
    page.keyboard.press("Escape")
    expect(page.get_by_test_id("device-panel")).to_be_hidden()
    assert page.evaluate(FOCUSED) == "device-toggle"
