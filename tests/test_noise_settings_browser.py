"""The dashboard's noise settings panel (web/src/noise-settings-panel.js) in a real browser against a real
gateway run with a device's noise settings: the top bar's "noise" button shows which are applied (device,
date, recording, values), at the three screen sizes; the operator's undo puts the defaults back and keeps
the file as .undone; a shared viewer sees the values, not the undo."""

from __future__ import annotations

import json

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s
from test_layout_browser import check_every_size, wait_connected
from test_noise_settings_filters import settings_file
from gateway.calibration import noise_settings

pytestmark = pytest.mark.browser
MS = 1000


def test_the_operator_sees_the_applied_settings_and_undoes_them(page: Page, gateway_process, tmp_path, monkeypatch):
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path))
    written = settings_file(tmp_path / "calibration")
    g = gateway_process("--source", "sim:rest", "--device", "sim", "--filter", "vqf")
    page.goto(g.http_url + "/")
    wait_connected(page)
    toggle = page.get_by_test_id("noise-settings-toggle")
    expect(toggle).to_be_visible()
    toggle.click()
    check_every_size(page, tmp_path, "noise-settings")  # the top bar's extra button and its panel fit
    page.set_viewport_size({"width": 1280, "height": 800})
    panel = page.get_by_test_id("noise-settings-panel")
    expect(panel).to_be_visible()
    expect(panel).to_contain_text("device sim, 2025-12-24 15:26 UTC from still.csv")
    values = page.get_by_test_id("noise-settings-values")
    expect(values).to_contain_text("rest: gyro threshold0.600 °/s")
    expect(values).to_contain_text("tilt gain0.700 1/s")
    expect(values.locator("tr")).to_have_count(6)
    # by keyboard: the opened panel has the focus, Escape closes it and gives it back to its toggle
    toggle.focus()
    page.keyboard.press("Enter")
    expect(panel).to_be_hidden()
    page.keyboard.press("Enter")
    expect(panel).to_be_visible()
    page.wait_for_function("document.getElementById('noise-settings-panel').contains(document.activeElement)",
                           timeout=timeout_s(5) * MS)
    page.keyboard.press("Escape")
    expect(panel).to_be_hidden()
    expect(toggle).to_be_focused()
    toggle.click()
    page.get_by_test_id("noise-settings-undo").click()
    expect(page.get_by_test_id("noise-settings-result")).to_contain_text("run with their defaults",
                                                                          timeout=timeout_s(10) * MS)
    expect(page.get_by_test_id("noise-settings-summary")).to_contain_text("none: the filters run with their defaults")
    expect(page.get_by_test_id("noise-settings-undo")).to_be_hidden()
    path = noise_settings.path_for("sim", tmp_path / "calibration")
    assert not path.exists() and json.loads(path.with_name(path.name + ".undone").read_text()) == written


def test_a_viewer_sees_the_values_and_no_undo(page: Page, gateway_process, tmp_path, monkeypatch):
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path))
    settings_file(tmp_path / "calibration")
    g = gateway_process("--source", "sim:rest", "--device", "sim", "--share", "--host", "127.0.0.1")
    viewer = g.wait_for_line("viewer link").split("): ", 1)[1].strip()
    page.goto(viewer)
    wait_connected(page)
    page.get_by_test_id("noise-settings-toggle").click()
    expect(page.get_by_test_id("noise-settings-values")).to_contain_text("bias σ at rest")
    expect(page.get_by_test_id("noise-settings-undo")).to_be_hidden()
