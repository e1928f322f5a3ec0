"""The board named as a person knows it, in a real browser (Debian's chromium via Playwright) against
an in-process gateway reading a protocol v1 board on a pty, the OS's port listing faked (pyserial's
list_ports has no entry for a pty): the calibration panel and the device panel say "Arduino Uno
(usb-2341-0043-…A0B1)", the whole id in their titles; at 1280x800, 1024x640 and 390x844, screenshots
in the test's tmp dir."""

import asyncio
import re
from dataclasses import dataclass

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s
from gateway.calibration import store
from gateway.calibration.apply import Calibration
from gateway.calibration.live import LiveCalibration
from gateway.serve.hub import Hub
from gateway.sources.serial_port import SerialSource
from gateway_harness import GatewayThread, running_gateway
from test_device_config import PtyBoard

pytestmark = pytest.mark.browser
MS = 1000
SIZES = [(1280, 800), (1024, 640), (390, 844)]
DEVICE = "usb-2341-0043-95530343834351A0B1"
SHOWN = "Arduino Uno (usb-2341-0043-…A0B1)"


@dataclass
class ListedPort:  # what list_ports says of an Arduino Uno on Linux
    device: str
    vid: int = 0x2341
    pid: int = 0x0043
    serial_number: str = "95530343834351A0B1"
    product: str = "Arduino Uno"
    manufacturer: str = "Arduino (www.arduino.cc)"
    description: str = "Arduino Uno"


class CalibratedBoardGateway(GatewayThread):
    """The gateway as the command line puts it together for a board: its stored calibration loaded."""

    async def _main(self) -> None:
        self._stop = asyncio.Event()
        source = self.make_source()
        hub = Hub()
        calibration = LiveCalibration.load(source.device_name(), None, hub.publish, source=source)
        async with running_gateway(source, hub=hub, calibration=calibration) as gateway:
            self.gateway = gateway
            await self.serving(gateway)


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_the_panels_name_the_board_and_keep_its_id(page: Page, tmp_path, monkeypatch, size):
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path / "config"))
    cal = Calibration(device=DEVICE, created_unix_s=1798110000.0)
    cal.set_gyro_offset((0.01, 0.02, 0.03))
    store.save(cal)
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.set_viewport_size({"width": size[0], "height": size[1]})
    with PtyBoard() as board:
        gateway = CalibratedBoardGateway(
            lambda: SerialSource(board.path, 115200, port_lookup=lambda url: ListedPort(url)))
        try:
            page.goto(gateway.gateway.http_url + "/")
            expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
            assert page.evaluate("window.imuscope.hello().board") == {"id": DEVICE, "name": "Arduino Uno"}
            source = page.get_by_test_id("source")  # the top bar: the board's name before its port
            expect(source).to_have_text(re.compile(rf"^Arduino Uno on serial port {re.escape(board.path)} at 115200 baud$"))
            expect(source).to_have_attribute("title", re.compile(r"^Arduino Uno on serial "))
            assert page.evaluate("document.documentElement.scrollWidth <= window.innerWidth")

            page.get_by_test_id("calibration-toggle").click()
            details = page.get_by_test_id("calibration-details")
            expect(details).to_contain_text(f"device {SHOWN} · created 2026-12-24 11:00 UTC")
            expect(details).to_have_attribute("title", re.compile(rf"^device Arduino Uno \({DEVICE}\) · created 2026-12-24 "))
            applied = page.get_by_test_id("calibration-applied")
            expect(applied).to_have_text(f"applied to this run: device {SHOWN}, saved 2026-12-24 11:00 UTC: gyro")
            expect(applied).to_have_attribute("title", f"applied to this run: device Arduino Uno ({DEVICE}), "
                                                       "saved 2026-12-24 11:00 UTC: gyro")
            assert DEVICE in page.get_by_test_id("calibration-toggle").get_attribute("title")
            page.screenshot(path=str(tmp_path / f"board-calibration-{size[0]}x{size[1]}.png"))
            page.get_by_test_id("calibration-close").click()

            toggle = page.get_by_test_id("device-toggle")
            expect(toggle).to_be_visible(timeout=timeout_s(20) * MS)
            toggle.click()
            shown = page.get_by_test_id("device-board")
            expect(shown).to_have_text(SHOWN)
            expect(shown).to_have_attribute("title", f"Arduino Uno: device {DEVICE} (its calibration is kept under "
                                                     "this id)")
            page.screenshot(path=str(tmp_path / f"board-device-{size[0]}x{size[1]}.png"))
            assert page.evaluate("document.documentElement.scrollWidth") <= size[0]
        finally:
            gateway.close()
    assert not errors
