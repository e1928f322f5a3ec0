"""The dashboard's optional spectrum chart (web/src/spectrum-chart.js) in a real browser against a real
gateway: off at first; toggled on over the simulator's vibration scenario it shows the injected tone as
its peak (within a bin) for the gyro and the accelerometer, and the layout holds at the three screen
sizes with it on (the layout test's checks; screenshots in tmp_path)."""

from __future__ import annotations

import re

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s
from gateway.sources.simulator import VIBRATION_HZ
from test_layout_browser import check_every_size, wait_connected

pytestmark = pytest.mark.browser
MS = 1000


def _peak(page: Page) -> tuple[float, float]:
    box = page.get_by_test_id("chart-spectrum")
    page.wait_for_function("() => document.querySelector('[data-testid=\"chart-spectrum\"]').dataset.peakHz",
                           timeout=timeout_s(20) * MS)
    return float(box.get_attribute("data-peak-hz")), float(box.get_attribute("data-bin-hz"))


def test_the_spectrum_chart_shows_the_vibration_tone(page: Page, gateway_process, tmp_path):
    g = gateway_process("--source", "sim:vibration@200")
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.set_viewport_size({"width": 1280, "height": 800})
    page.goto(g.http_url + "/")
    wait_connected(page)
    chart = page.get_by_test_id("chart-spectrum")
    expect(chart).to_be_hidden()  # off: the first screen stays as it was
    toggle = page.get_by_test_id("spectrum-toggle")
    expect(toggle).to_have_attribute("aria-pressed", "false")
    toggle.click()
    expect(chart).to_be_visible()
    expect(toggle).to_have_attribute("aria-pressed", "true")
    peak_hz, bin_hz = _peak(page)
    assert abs(peak_hz - VIBRATION_HZ) <= bin_hz, (peak_hz, bin_hz)
    expect(page.get_by_test_id("spectrum-peak")).to_contain_text(f"peak {peak_hz:.1f} Hz")
    expect(chart.locator("canvas")).to_have_count(1)
    # the gyro in °/s like every other chart of the page (the wire's rad/s converted)
    expect(chart.locator(".chart-plot")).to_have_attribute("aria-label", re.compile(r"gyro in °/s/√Hz"))

    page.get_by_test_id("spectrum-chart-sensor").select_option("accel")
    page.get_by_test_id("spectrum-chart-axis").select_option("2")  # the table shakes vertically: z
    page.evaluate("document.querySelector('[data-testid=\"chart-spectrum\"]').dataset.peakHz = ''")
    peak_hz, bin_hz = _peak(page)
    assert abs(peak_hz - VIBRATION_HZ) <= bin_hz, (peak_hz, bin_hz)

    check_every_size(page, tmp_path, "spectrum")
    for width, height in ((1280, 800), (1024, 640)):  # the column's first chart on a desktop's first screen
        page.set_viewport_size({"width": width, "height": height})
        page.wait_for_function("() => new Promise((r) => requestAnimationFrame(() => r(true)))")
        box = chart.bounding_box()
        assert 0 <= box["y"] and box["y"] + box["height"] <= height and box["height"] >= 150, (width, box)
    shots = sorted(p.name for p in tmp_path.glob("spectrum-*.png"))
    assert shots == ["spectrum-1024x640.png", "spectrum-1280x800.png", "spectrum-390x844.png"]
    toggle.click()
    expect(chart).to_be_hidden()
    assert errors == []


def test_the_spectrum_opens_from_the_address_and_says_when_no_peak_stands_out(page: Page, gateway_process):
    g = gateway_process("--source", "sim:rest@200")
    page.goto(g.http_url + "/?spectrum=gyro")
    wait_connected(page)
    expect(page.get_by_test_id("chart-spectrum")).to_be_visible()
    expect(page.get_by_test_id("spectrum-peak")).to_contain_text("no peak", timeout=timeout_s(20) * MS)
    expect(page.get_by_test_id("spectrum-peak")).to_contain_text("at 200 Hz")
