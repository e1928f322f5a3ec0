"""The dashboard's filter select on a replay of a foreign MCAP whose Imu carries its own orientation
(mcap-ros2-support's writer), in Debian's chromium against a real `python -m gateway`: it offers
"recorded orientation" (chosen) beside the filters, a filter re-filters the raw fields (the board
follows the filter, the label says "replay: vqf"), and "recorded orientation" plays the file's again.
A file whose angular velocity is marked unknown offers the recorded orientation alone and says why."""

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s
from test_mcap_foreign import expected, write_foreign

pytestmark = pytest.mark.browser
MS = 1000
ROWS = 2400  # 12 s at 200 Hz


def wait_for(page: Page, condition: str, timeout: float = 10) -> None:
    page.wait_for_function(f"window.imuscope !== undefined && (() => {condition})()", timeout=timeout_s(timeout) * MS)


def paused_at(page: Page, t_s: float) -> None:
    page.evaluate(f"window.imuscope.replayControl({{action: 'seek', t_s: {t_s!r}}})")
    wait_for(page, f"window.imuscope.timeline().t_s === {t_s!r} && window.imuscope.latest().t === {t_s!r}")


def test_the_filter_select_refilters_a_recorded_orientation_and_goes_back(page: Page, gateway_process, tmp_path):
    path = tmp_path / "robot.mcap"
    write_foreign(path, ROWS, orientation=True)
    g = gateway_process("--source", f"replay:{path}", "--filter", "vqf")
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("timeline")).to_be_visible(timeout=timeout_s(15) * MS)
    select = page.get_by_test_id("filter-select")
    expect(select).to_be_enabled()
    assert select.evaluate("s => s.selectedOptions[0].textContent") == "recorded orientation"
    options = select.evaluate("s => [...s.options].map((o) => [o.value, o.disabled])")
    assert options[0] == ["", False] and ["vqf", False] in options and ["complementary", False] in options
    expect(page.get_by_test_id("filter-description")).to_contain_text("orientation recorded in the file")
    wait_for(page, "window.imuscope._internals.ghost.labels().main === 'replay: recorded orientation'")
    page.evaluate("window.imuscope.replayControl({action: 'pause'})")
    wait_for(page, "window.imuscope.timeline().state === 'paused'")
    t = page.evaluate("window.imuscope.timeline().start_s")
    k = 1500
    paused_at(page, t + k / 200)
    assert page.evaluate("window.imuscope.latest().q") == pytest.approx(list(expected(k)[2]), abs=1e-5)

    select.select_option("vqf")  # re-filter the raw fields
    wait_for(page, "window.imuscope.config().filter?.name === 'vqf'")
    wait_for(page, "window.imuscope._internals.ghost.labels().main === 'replay: vqf'")
    assert select.input_value() == "vqf"
    wait_for(page, "window.imuscope.timeline().filtersProgress === null", 30)  # the pass over the file is done
    paused_at(page, t + 2000 / 200)
    q = page.evaluate("window.imuscope.latest().q")
    assert q != pytest.approx(list(expected(2000)[2]), abs=1e-3)  # the filter's, not the file's
    assert abs(sum(v * v for v in q) - 1) < 1e-5
    wait_for(page, "window.imuscope.health().mode === '9D'")  # the MagneticField topic feeds it

    select.select_option("")  # back to the recorded orientation
    wait_for(page, "window.imuscope.config().filter === null")
    wait_for(page, "window.imuscope._internals.ghost.labels().main === 'replay: recorded orientation'")
    paused_at(page, t + 600 / 200)
    assert page.evaluate("window.imuscope.latest().q") == pytest.approx(list(expected(600)[2]), abs=1e-5)
    expect(page.get_by_test_id("compare-select")).to_be_disabled()
    assert not errors


def test_raw_fields_marked_unknown_offer_the_recorded_orientation_alone(page: Page, gateway_process, tmp_path):
    path = tmp_path / "nogyro.mcap"
    write_foreign(path, 400, orientation=True, gyro=False)
    g = gateway_process("--source", f"replay:{path}")
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("timeline")).to_be_visible(timeout=timeout_s(15) * MS)
    select = page.get_by_test_id("filter-select")
    expect(page.get_by_test_id("filter-description")).to_contain_text("marked unknown", timeout=timeout_s(10) * MS)
    expect(select).to_be_disabled()
    assert select.evaluate("s => s.selectedOptions[0].textContent") == "recorded orientation"
    assert "cannot be re-filtered" in (select.get_attribute("title") or "")
