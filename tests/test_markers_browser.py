"""Markers in a real browser (Debian's chromium via Playwright) against a real `python -m gateway`:
the operator drops them during a recording with the M key and with the button (the name field: Enter
drops, Escape cancels), the replay of that recording shows them on its timeline, and each way of jumping
to one (the list, previous / next, a tick) puts the position on the marker's time. Screenshots at the
layout test's three sizes, with its checks (nothing outside the viewport, nothing overlapping)."""

import pytest
from playwright.sync_api import Page, expect

from gateway.outputs.markers import read_markers

from conftest import timeout_s
from test_layout_browser import check_every_size, wait_connected

pytestmark = pytest.mark.browser
MS = 1000


def wait_for(page: Page, condition: str, timeout: float = 10) -> None:
    # (the page's hooks come with its modules, after the 3D view's first picture)
    page.wait_for_function(f"window.imuscope !== undefined && (() => {condition})()", timeout=timeout_s(timeout) * MS)


@pytest.mark.parametrize("fmt", ["csv", "mcap"])
def test_drop_markers_while_recording_then_jump_to_them_in_the_replay(page: Page, gateway_process, tmp_path, fmt):
    recordings = tmp_path / "recordings"
    g = gateway_process("--source", "sim:motion@100", "--recordings-dir", str(recordings))
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(g.http_url + "/")
    wait_connected(page)
    drop = page.get_by_test_id("marker-drop")
    expect(drop).to_be_hidden()  # no recording: nothing to mark
    page.get_by_test_id("record-format").select_option(fmt)
    page.get_by_test_id("record-toggle").click()
    wait_for(page, "window.imuscope.recording().rows > 100", 15)
    expect(drop).to_be_visible()

    # the key: the name field opens with "marker 1" chosen; a name typed over it, Enter drops it
    name_field = page.get_by_test_id("marker-name")
    before_t = page.evaluate("window.imuscope.latest().t")
    page.locator("body").press("m")
    expect(name_field).to_be_focused()
    after_t = page.evaluate("window.imuscope.latest().t")
    assert name_field.input_value() == "marker 1"
    name_field.press_sequentially("knee bend")
    page.wait_for_timeout(500)  # (typing takes time: the marker keeps the moment of the key)
    enter_t = page.evaluate("window.imuscope.latest().t")
    name_field.press("Enter")
    expect(page.get_by_test_id("marker-prompt")).to_be_hidden()
    wait_for(page, "window.imuscope.recording().markers === 1")
    expect(page.get_by_test_id("recording-status")).to_contain_text("1 marker")
    expect(page.get_by_test_id("messages")).to_contain_text("knee bend")

    # the button: Escape cancels (nothing dropped), then Enter keeps the name offered
    drop.click()
    assert name_field.input_value() == "marker 2"
    name_field.press("Escape")
    expect(page.get_by_test_id("marker-prompt")).to_be_hidden()
    page.wait_for_timeout(300)
    assert page.evaluate("window.imuscope.recording().markers") == 1
    page.wait_for_function("window.imuscope && window.imuscope.recording().rows > 400", timeout=timeout_s(15) * MS)
    drop.click()
    name_field.press("Enter")
    wait_for(page, "window.imuscope.recording().markers === 2")
    # a bad name: the gateway's one clear error, nothing dropped
    drop.click()
    name_field.fill("<script>")
    name_field.press("Enter")
    expect(page.get_by_test_id("messages")).to_contain_text("letters, digits, spaces", timeout=timeout_s(10) * MS)
    assert page.evaluate("window.imuscope.recording().markers") == 2
    check_every_size(page, tmp_path, f"recording-markers-{fmt}")
    page.set_viewport_size({"width": 1280, "height": 800})
    drop.click()
    page.screenshot(path=str(tmp_path / f"marker-name-{fmt}-1280x800.png"))
    name_field.press("Escape")

    name = page.evaluate("window.imuscope.recording().name")
    page.get_by_test_id("record-toggle").click()
    wait_for(page, "window.imuscope.recording().state === 'stopped'")
    stored = read_markers(recordings / name)
    assert [m.name for m in stored.markers] == ["knee bend", "marker 2"] and stored.note is None
    assert before_t <= stored.markers[0].t_s <= after_t < enter_t - 0.3  # when M was pressed, not Enter

    # the replay: the markers on the timeline
    page.evaluate("window.imuscope.openRecordings()")
    row = page.locator(f'[data-testid="recordings-list"] tr[data-name="{name}"]')
    expect(row.get_by_test_id("recording-markers")).to_have_text("markers (2)", timeout=timeout_s(10) * MS)
    row.get_by_test_id("recording-replay").click()
    expect(page.get_by_test_id("timeline")).to_be_visible(timeout=timeout_s(15) * MS)
    wait_for(page, "window.imuscope.markers().length === 2", 15)
    page.get_by_test_id("recordings-close").click()
    ticks = page.get_by_test_id("marker-tick")
    expect(ticks).to_have_count(2)
    expect(ticks.first).to_be_visible()
    page.evaluate("window.imuscope.replayControl({action: 'pause'})")
    wait_for(page, "window.imuscope.timeline().state === 'paused'")
    markers = page.evaluate("window.imuscope.markers()")
    assert [m["t_s"] for m in markers] == pytest.approx([m.t_s for m in stored.markers], abs=1e-6)

    def lands_on(i: int) -> None:
        wait_for(page, f"window.imuscope.timeline().t_s === {markers[i]['t_s']!r}"
                       f" && window.imuscope.latest().t === {markers[i]['t_s']!r}")

    page.get_by_test_id("marker-list").select_option(index=2)  # (0 is the list's title)
    lands_on(1)
    page.get_by_test_id("marker-prev").click()
    lands_on(0)
    page.get_by_test_id("marker-next").click()
    lands_on(1)
    ticks.first.click()
    lands_on(0)
    # the tick sits where the slider puts that time
    slider = page.get_by_test_id("timeline-slider").bounding_box()
    tick = ticks.nth(1).bounding_box()
    tl = page.evaluate("window.imuscope.timeline()")
    fraction = (markers[1]["t_s"] - tl["start_s"]) / (tl["end_s"] - tl["start_s"])
    assert tick["x"] + tick["width"] / 2 == pytest.approx(slider["x"] + 8 + fraction * (slider["width"] - 16), abs=3)
    check_every_size(page, tmp_path, f"replay-markers-{fmt}", ("timeline-play",))
    assert not errors


def test_a_viewer_sees_the_markers_and_follows_the_operators_jump(page: Page, gateway_process, tmp_path):
    from gateway.outputs.markers import Marker, write_sidecar
    from test_timeline_browser import write_recording
    path = write_recording(tmp_path / "session.csv", 20.0)
    write_sidecar(path, [Marker("start line", 3.0, 3.0), Marker("finish", 15.5, 15.5)])
    g = gateway_process("--source", f"replay:{path}", "--share", "--host", "127.0.0.1")
    viewer_link = g.wait_for_line("viewer link").split("): ", 1)[1].strip()
    operator_link = g.wait_for_line("operator link").split("): ", 1)[1].strip()
    page.goto(operator_link)
    wait_for(page, "window.imuscope.markers().length === 2", 15)
    viewer = page.context.new_page()
    viewer.goto(viewer_link)  # after the replay loaded: its hello carries them
    wait_for(viewer, "window.imuscope.markers().length === 2", 15)
    expect(viewer.get_by_test_id("marker-tick")).to_have_count(2)
    expect(viewer.get_by_test_id("marker-next")).to_be_disabled()
    expect(viewer.get_by_test_id("marker-drop")).to_be_hidden()
    viewer.locator("body").press("m")  # no name field for a viewer
    expect(viewer.get_by_test_id("marker-prompt")).to_be_hidden()
    page.evaluate("window.imuscope.replayControl({action: 'pause'})")
    wait_for(page, "window.imuscope.timeline().state === 'paused'")
    page.evaluate("window.imuscope.replayControl({action: 'seek', t_s: 10})")
    wait_for(page, "window.imuscope.timeline().t_s === 10")
    page.get_by_test_id("marker-next").click()
    wait_for(viewer, "window.imuscope.timeline().t_s === 15.5")
    page.get_by_test_id("marker-prev").click()
    wait_for(viewer, "window.imuscope.timeline().t_s === 3")
