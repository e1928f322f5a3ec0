"""The display frame (issue 20, "your own object": ENU / NED / NWU for the world axes and the readouts), in
a real browser (Debian's chromium) against a real gateway reading quaternion lines from a pty, at
1280x800, 1024x640 and 390x844 with screenshots (tmp dir): a known quaternion's readouts turn as the
frame math says (web/test/display-frame.test.mjs has the math), the world axes' legend and the 3D
view's axes follow, the choice is kept in this browser, and the wire stays ENU."""

import math
import os
import re
import threading
import tty

import pytest
from playwright.sync_api import Page, TimeoutError as PlaywrightTimeout, expect

from conftest import timeout_s

pytestmark = pytest.mark.browser

MS = 1000
SIZES = [(1280, 800), (1024, 640), (390, 844)]
S = math.sqrt(0.5)
# the board flat with its x to the north: 90° about Up in ENU
NORTH = b"0.7071 0.0000 0.0000 0.7071\r\n"
EXPECTED = {  # frame -> (quaternion readout, euler readout as a pattern, legend)
    "ENU": (f"{S:.4f} 0.0000 0.0000 {S:.4f}", r"^0\.0 0\.0 90\.0$", "E N Up world axes (ENU)"),
    "NED": ("0.0000 1.0000 0.0000 0.0000", r"^-?180\.0 0\.0 0\.0$", "N E Down world axes (NED)"),  # z down: roll 180
    "NWU": ("1.0000 0.0000 0.0000 0.0000", r"^0\.0 0\.0 0\.0$", "N W Up world axes (NWU)"),
}


@pytest.fixture
def pty_line_source():
    """A pty the gateway reads; the same quaternion line goes out every 20 ms (samples that stop are a stall)."""
    master, slave = os.openpty()
    tty.setraw(slave)
    stop = threading.Event()

    def feed():
        while not stop.wait(0.02):
            try:
                os.write(master, NORTH)
            except OSError:
                return

    thread = threading.Thread(target=feed, daemon=True)
    thread.start()
    yield os.ttyname(slave)
    stop.set()
    thread.join(timeout=2)
    for fd in (master, slave):
        try:
            os.close(fd)
        except OSError:
            pass


def shows(page: Page, frame: str) -> None:
    quaternion, euler, legend = EXPECTED[frame]
    expect(page.get_by_test_id("quaternion")).to_have_text(quaternion, timeout=timeout_s(10) * MS)
    expect(page.get_by_test_id("euler")).to_have_text(re.compile(euler))
    expect(page.get_by_test_id("euler-key")).to_have_text("roll pitch yaw °" + ("" if frame == "ENU" else f" {frame}"))
    expect(page.get_by_test_id("legend-world")).to_have_text(legend)
    # the 3D view drew its axes in that frame; the board itself is where the wire puts it (ENU)
    page.wait_for_function("f => window.imuscope.drawnView().world_frame === f", arg=frame, timeout=timeout_s(10) * MS)
    board = page.evaluate("window.imuscope.drawnView().board_q")
    assert board == pytest.approx([S, 0, 0, S], abs=1e-3)


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_a_known_quaternion_reads_as_the_frame_math_says_and_the_choice_is_kept(page: Page, gateway_process,
                                                                                pty_line_source, tmp_path, size):
    path = pty_line_source
    page.set_viewport_size({"width": size[0], "height": size[1]})
    g = gateway_process("--source", f"serial:{path}")
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    shows(page, "ENU")
    for frame in ("NED", "NWU", "NED"):
        # the select in the object panel (on a phone: its sheet at the foot of the screen)
        page.get_by_test_id("object-toggle").click()
        page.get_by_test_id("display-frame").select_option(frame)
        page.get_by_test_id("object-close").click()
        shows(page, frame)
        # the charts' orientation in that frame too: the newest euler row (a chart out of sight is not drawn)
        # (the frame changed on this page: its rows before the change stay as they were drawn)
        page.get_by_test_id("chart-euler").scroll_into_view_if_needed()
        want = {"ENU": [0, 0, 90], "NED": [180, 0, 0], "NWU": [0, 0, 0]}[frame]
        newest = """(want) => { const d = window.imuscope.chartData('euler'); if (!d || !d.t_s.length) return false;
            const v = d.values, row = [Math.abs(v.roll.at(-1)), v.pitch.at(-1), v.yaw.at(-1)];
            return row.every((x, i) => Math.abs(x - want[i]) <= 0.1); }"""
        try:
            page.wait_for_function(newest, arg=want, timeout=timeout_s(10) * MS)
        except PlaywrightTimeout:
            row = page.evaluate("(() => { const v = window.imuscope.chartData('euler').values;"
                                " return [v.roll.at(-1), v.pitch.at(-1), v.yaw.at(-1)]; })()")
            raise AssertionError(f"{frame}: the euler chart's newest row is {row}, not {want}") from None
        page.evaluate("window.scrollTo(0, 0)")
        page.screenshot(path=str(tmp_path / f"frame-{frame}-{size[0]}x{size[1]}.png"))
    assert page.evaluate("localStorage.getItem('imuscope.displayFrame')") == "NED"
    page.reload()  # kept for the next visit
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    shows(page, "NED")
    expect(page.get_by_test_id("display-frame")).to_have_value("NED")
    # the wire is still ENU: what the gateway sent is the page's state as it came
    assert page.evaluate("window.imuscope.latest().q") == pytest.approx([S, 0, 0, S], abs=1e-3)
    assert page.evaluate("window.imuscope.latest().euler_deg")["yaw"] == pytest.approx(90, abs=0.1)
