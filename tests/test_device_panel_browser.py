"""The device panel in a real browser (Debian's chromium via Playwright) against a real
`python -m gateway` running the real firmware in simavr: the operator reads the board's INFO,
changes the rate and a full scale, gets a too-fast rate refused in words, stops and starts the
stream; a shared viewer has no panel."""

import re

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s

pytestmark = [pytest.mark.browser, pytest.mark.external]  # simavr

MS = 1000


def test_the_operator_changes_the_rate_and_a_viewer_has_no_panel(page: Page, gateway_process):
    g = gateway_process("--source", "firmware-sim:rest", "--share", "--host", "127.0.0.1", "--filter", "complementary")
    viewer_link = re.search(r"https?://\S+", g.wait_for_line("viewer link")).group(0)
    operator_link = re.search(r"https?://\S+", g.wait_for_line("operator link")).group(0)
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(operator_link)
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)

    toggle = page.get_by_role("button", name="device", exact=True)
    expect(toggle).to_be_visible(timeout=timeout_s(30) * MS)
    toggle.click()
    panel = page.get_by_role("region", name="board configuration")
    expect(panel).to_be_visible()
    expect(page.get_by_test_id("device-firmware")).to_have_text("1.0.0", timeout=timeout_s(30) * MS)
    expect(page.get_by_test_id("device-gyro")).to_contain_text("WHO_AM_I 0xd7")
    expect(page.get_by_test_id("device-rate")).to_have_text("200 Hz")
    expect(page.get_by_test_id("device-link")).to_have_text("52 % of 115,200 bit/s (at most 307 Hz)")

    page.get_by_label("sample rate in Hz").select_option("100")
    page.get_by_label("accelerometer full scale in g").select_option("8")
    page.get_by_role("button", name="apply").click()
    result = page.get_by_test_id("device-result")
    expect(result).to_contain_text("rate 100 Hz: done", timeout=timeout_s(20) * MS)
    expect(result).to_contain_text("accelerometer ±8 g: done")
    expect(page.get_by_test_id("device-rate")).to_have_text("100 Hz")
    expect(page.get_by_test_id("device-accel")).to_contain_text("±8 g")
    expect(page.get_by_test_id("device-link")).to_contain_text("26 % of 115,200 bit/s")
    page.wait_for_function("window.imuscope && window.imuscope.sampleRate() > 90 && window.imuscope.sampleRate() < 110",
                           timeout=timeout_s(20) * MS)

    page.get_by_label("sample rate in Hz").select_option("400")
    page.get_by_role("button", name="apply").click()
    expect(result).to_have_text("set refused: 400 Hz needs 120,000 bit/s; the link has 115,200 "
                                "(SAMPLE frames may use 80% of it: at most 307 Hz at this baud)",
                                timeout=timeout_s(10) * MS)
    expect(page.get_by_test_id("device-rate")).to_have_text("100 Hz")

    page.get_by_role("button", name="stop the sample stream").click()
    expect(page.get_by_test_id("device-streaming")).to_have_text("stopped", timeout=timeout_s(20) * MS)
    page.get_by_role("button", name="start the sample stream").click()
    expect(page.get_by_test_id("device-streaming")).to_have_text("on", timeout=timeout_s(20) * MS)

    viewer = page.context.new_page()
    viewer.goto(viewer_link)
    expect(viewer.get_by_test_id("shared-badge")).to_be_visible(timeout=timeout_s(15) * MS)
    viewer.wait_for_function("window.imuscope && window.imuscope.hello() && window.imuscope.hello().device !== null",
                             timeout=timeout_s(15) * MS)
    assert viewer.evaluate("window.imuscope.hello().device.info.rate_hz") == 100  # viewers see the settings
    expect(viewer.get_by_test_id("device-toggle")).to_be_hidden()
    expect(viewer.get_by_test_id("device-panel")).to_be_hidden()
    assert not errors
