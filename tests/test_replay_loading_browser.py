"""A long recording in the dashboard while it loads (sources/replay_loading.py plays its first rows
meanwhile): the timeline bar is there from the first sample and says how much is read, the slider and
step wait (the gateway refuses a seek until the whole is read), and once it is whole the bar shows the
duration and seeks. Debian's chromium via Playwright, on an in-process gateway whose loader is held
after its first block (the browser tests' main thread belongs to Playwright: the gateway runs on its own
event loop in a thread)."""

from __future__ import annotations

import re

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s
from gateway.sources.replay import ReplaySource
from gateway_harness import GatewayThread
from test_replay_loading import hold_loading_after_the_first_block, long_csv  # noqa: F401 - the fixture

pytestmark = pytest.mark.browser
MS = 1000


def test_a_loading_recording_says_how_much_is_read_and_seeks_once_whole(page: Page, long_csv,  # noqa: F811
                                                                         monkeypatch):
    gate = hold_loading_after_the_first_block(monkeypatch)
    g = GatewayThread(lambda: ReplaySource(str(long_csv), speed=1.0))
    try:
        page.set_viewport_size({"width": 1280, "height": 800})
        page.goto(g.gateway.http_url + "/")
        state = page.get_by_test_id("timeline-state")
        expect(state).to_contain_text(re.compile(r"loading the recording \d+ %"), timeout=timeout_s(20) * MS)
        assert gate.reached.is_set()
        expect(page.get_by_test_id("timeline-slider")).to_be_disabled()
        expect(page.get_by_test_id("timeline-step")).to_be_disabled()
        expect(page.get_by_test_id("timeline-play")).to_be_enabled()  # pause and play work while it loads
        expect(page.get_by_test_id("timeline-position")).to_have_text(re.compile(r"^\d\d:\d\d\.\d{3} / …$"))

        gate.open()
        expect(state).not_to_contain_text("loading", timeout=timeout_s(20) * MS)
        expect(page.get_by_test_id("timeline-slider")).to_be_enabled()
        expect(page.get_by_test_id("timeline-position")).to_have_text(re.compile(r"/ 00:(39|40)\.\d{3}$"))
        page.get_by_test_id("timeline-play").click()  # pause, then seek by the slider: it lands
        page.get_by_test_id("timeline-slider").fill("30")
        expect(page.get_by_test_id("timeline-position")).to_have_text(re.compile(r"^00:(29|30)\.\d{3} / "),
                                                                       timeout=timeout_s(10) * MS)
    finally:
        gate.open()
        g.close()
