"""The live spectrum page (web/spectrum.html) in a real browser against a real gateway: the PSD it draws
of the simulator's resting gyro is the simulator's noise density; the dashboard's spectrum chart links to it."""


import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s

pytestmark = pytest.mark.browser

MS = 1000


def test_the_live_spectrum_shows_the_gyro_noise_density(page: Page, gateway_process):
    g = gateway_process("--source", "sim:rest@200")
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(g.http_url + "/?token=abc&stream=main")
    page.get_by_test_id("spectrum-toggle").click()
    link = page.get_by_test_id("spectrum-link")
    expect(link).to_have_attribute("href", "/spectrum.html?sensor=gyro&token=abc&stream=main")
    page.goto(g.http_url + "/spectrum.html?sensor=gyro&seconds=5")
    page.wait_for_function("window.imuscopeSpectrum && window.imuscopeSpectrum.samples >= 900",
                           timeout=timeout_s(30) * MS)
    spectrum = page.evaluate("window.imuscopeSpectrum")
    assert spectrum["sensor"] == "gyro" and abs(spectrum["fs"] - 200) < 1
    band = [d for axis in spectrum["density"] for f, d in zip(spectrum["f"], axis) if 20 < f < 90]
    level = sorted(band)[len(band) // 2]
    # the L3GD20H's 0.011 °/s/√Hz, which the simulator uses, in the page's °/s (not the wire's rad/s)
    assert level == pytest.approx(0.011, rel=0.25)
    expect(page.get_by_test_id("spectrum-chart").locator("canvas")).to_have_count(1)
    page.get_by_test_id("spectrum-sensor").select_option("accel")
    page.wait_for_function("window.imuscopeSpectrum.sensor === 'accel'", timeout=timeout_s(15) * MS)
    assert errors == []
