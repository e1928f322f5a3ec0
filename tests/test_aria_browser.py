"""Screen-reader names in a real browser (Debian's chromium): every interactive element of the
dashboard (with its recordings and calibration panels open) and of the side-by-side page has an
accessible name made of words, as the browser computes it (Playwright's accessible-name check);
the charts and the 3D views are images named by what they show."""

import re

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s

pytestmark = pytest.mark.browser
MS = 1000
INTERACTIVE = "button, select, input, textarea, a[href], [role='button'], [tabindex]:not([tabindex='-1'])"
WORDS = re.compile(r"[A-Za-z]{2,}")  # not empty, and not a bare symbol such as "×"


def check_every_interactive_element(page: Page) -> int:
    controls = page.locator(INTERACTIVE)
    checked = 0
    for i in range(controls.count()):
        control = controls.nth(i)
        if not control.is_visible():
            continue
        what = control.evaluate("e => e.outerHTML.slice(0, 120)")
        try:
            expect(control).to_have_accessible_name(WORDS, timeout=2 * MS)
        except AssertionError as exc:
            raise AssertionError(f"no accessible name: {what}") from exc
        checked += 1
    return checked


def test_every_control_of_the_dashboard_has_a_name(page: Page, gateway_process, tmp_path):
    g = gateway_process("--source", "sim:motion@100", "--calibration", str(tmp_path / "cal.json"))
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    page.get_by_test_id("recordings-toggle").click()
    expect(page.get_by_test_id("recordings-panel")).to_be_visible()
    page.get_by_test_id("calibration-toggle").click()
    expect(page.get_by_test_id("calibration-panel")).to_be_visible()
    assert check_every_interactive_element(page) >= 15
    for select, name in (("filter-select", "orientation filter"), ("compare-select", "compare with a second filter"),
                         ("record-format", "recording format")):
        expect(page.get_by_test_id(select)).to_have_accessible_name(name)
    # the 3D view and each chart: an image with a name saying what it shows
    expect(page.get_by_test_id("view3d")).to_have_attribute("role", "img")
    expect(page.get_by_test_id("view3d")).to_have_accessible_name(re.compile(r"^3D view: the board"))
    charts = page.locator(".chart:visible .chart-plot")
    assert charts.count() >= 5
    for i in range(charts.count()):
        expect(charts.nth(i)).to_have_attribute("role", "img")
        expect(charts.nth(i)).to_have_accessible_name(re.compile(r"^\w+ chart.*: .+, the last 10 s$"))
    expect(page.get_by_role("img", name=re.compile(r"^gyro chart in °.s: x, y, z"))).to_have_count(1)


def test_every_control_of_the_side_by_side_page_has_a_name(page: Page, gateway_process):
    g = gateway_process("--source", "a=sim:rest", "--source", "b=sim")
    page.goto(g.http_url + "/side-by-side.html?streams=a,b")
    expect(page.get_by_test_id("stream-view-b").get_by_test_id("connection")).to_have_text(
        "connected", timeout=timeout_s(20) * MS)
    assert check_every_interactive_element(page) >= 3
    for name in ("a", "b"):
        expect(page.get_by_role("img", name=re.compile(f"^3D view of stream {name}:"))).to_have_count(1)
        expect(page.get_by_role("region", name=f"stream {name}")).to_have_count(1)
