"""A long recording in the dashboard while it loads (sources/replay_loading.py plays its first rows
meanwhile): the timeline bar is there from the first sample and says how much is read, the slider and
step wait (the gateway refuses a seek until the whole is read), and once it is whole the bar shows the
duration and seeks. Debian's chromium via Playwright, on an in-process gateway whose loader is held
after its first block (the browser tests' main thread belongs to Playwright: the gateway runs on its own
event loop in a thread)."""

from __future__ import annotations

import asyncio
import re
import threading

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s
from gateway.sources import replay_loading
from gateway.sources.replay import ReplaySource
from gateway_harness import running_gateway
from test_replay_loading import Gate, long_csv  # noqa: F401 - the fixture: 40 s at 400 Hz, several blocks

pytestmark = pytest.mark.browser
MS = 1000


class ReplayGatewayThread:
    def __init__(self, path) -> None:
        self.path = path
        self.ready = threading.Event()
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_until_complete, args=(self._main(),), daemon=True)
        self.thread.start()
        if not self.ready.wait(timeout_s(20)):
            raise RuntimeError("the gateway did not start")

    async def _main(self) -> None:
        self._stop = asyncio.Event()
        async with running_gateway(ReplaySource(str(self.path), speed=1.0)) as gateway:
            self.gateway = gateway
            self.ready.set()
            await self._stop.wait()

    def close(self) -> None:
        self.loop.call_soon_threadsafe(self._stop.set)
        self.thread.join(timeout_s(20))


def test_a_loading_recording_says_how_much_is_read_and_seeks_once_whole(page: Page, long_csv,  # noqa: F811
                                                                         monkeypatch):
    gate, real = Gate(), replay_loading.read_narrow_blocks

    def held_after_the_first_block(*args, **kwargs):
        for i, block in enumerate(real(*args, **kwargs)):
            yield block
            if i == 0:
                gate.hold()
    monkeypatch.setattr(replay_loading, "read_narrow_blocks", held_after_the_first_block)
    g = ReplayGatewayThread(long_csv)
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
