"""A board's calibration follows the board (gateway/sources/usb_identity.py): its USB identity as
pyserial's list_ports gives it, on every OS's port names; ptys (no USB) stand in for the ports, the
identity lookup injected; a file saved under the port's name is adopted by the first board that opens
that port, and never applied to another board there."""

import json
from dataclasses import dataclass

from gateway.calibration import store
from gateway.calibration.apply import Calibration
from gateway.calibration.live import LiveCalibration
from gateway.sources import usb_identity
from gateway.sources.serial_port import SerialSource
from gateway.sources.usb_identity import NAME_MAX_CHARS, board_name, port_info, usb_device_id

from conftest import PtyPort


@dataclass
class Port:  # the fields of serial.tools.list_ports_common.ListPortInfo read here
    device: str
    vid: int | None = 0x2341
    pid: int | None = 0x0043
    serial_number: str | None = "95530343834351A0B1"
    product: object = None
    manufacturer: object = None
    description: object = "n/a"


def test_the_id_is_vendor_product_and_serial_number():
    assert usb_device_id(Port("/dev/ttyACM0")) == "usb-2341-0043-95530343834351A0B1"
    assert usb_device_id(Port("COM3", 0x1A86, 0x7523, "A9 0x:/..\\1")) == "usb-1a86-7523-A90x1"
    # no serial number (a pty, many CH340 clones), or no USB at all: no identity
    assert usb_device_id(Port("/dev/ttyUSB0", serial_number=None)) is None
    assert usb_device_id(Port("/dev/ttyUSB0", serial_number=" :: ")) is None
    assert usb_device_id(Port("/dev/ttyS0", vid=None, pid=None)) is None
    assert usb_device_id(None) is None
    assert len(usb_device_id(Port("COM3", serial_number="9" * 500))) == len("usb-2341-0043-") + 64


def test_the_board_is_named_as_the_os_names_it_on_each_os():
    # Linux and macOS: the USB product string (the maker's name put before one that lacks it)
    assert board_name(Port("/dev/ttyACM0", product="Arduino Uno", manufacturer="Arduino (www.arduino.cc)",
                           description="Arduino Uno")) == "Arduino Uno"
    assert board_name(Port("/dev/ttyUSB0", product="FT232R USB UART", manufacturer="FTDI")) == "FTDI FT232R USB UART"
    assert board_name(Port("/dev/ttyUSB1", product="USB2.0-Serial", manufacturer="QinHeng Electronics, Inc.")) == \
        "QinHeng Electronics USB2.0-Serial"
    # Windows: no product, the friendly name without its "(COM3)"
    assert board_name(Port("COM3", manufacturer="Arduino LLC (www.arduino.cc)", description="Arduino Uno (COM3)")) == \
        "Arduino Uno"
    assert board_name(Port("COM4", manufacturer="Microsoft", description="USB Serial Device (COM4)")) == \
        "USB Serial Device"
    # nothing but the port's own name, or pyserial's "n/a": no name (the id is all there is)
    assert board_name(Port("/dev/ttyS0", vid=None, pid=None, description="ttyS0")) is None
    assert board_name(Port("/dev/cu.usbmodem1101", product="n/a")) is None
    assert board_name(Port("COM5", description="COM5")) is None
    assert board_name(None) is None


def test_a_name_from_the_os_is_one_bounded_printable_line():
    """USB descriptors are whatever the board's maker (or anyone) programmed: the name that goes on the
    wire has no control, format or line characters and at most NAME_MAX_CHARS."""
    hostile = "Evil\x1b[2J\u202eBoard\r\n\x00Name\u200b" + "x" * 5000
    name = board_name(Port("/dev/ttyACM0", product=hostile))
    assert name is not None and len(name) == NAME_MAX_CHARS and name.endswith("\u2026"), name
    assert name.startswith("Evil [2J Board Name x")
    assert all(ch.isprintable() for ch in name)
    assert board_name(Port("/dev/ttyACM0", product=b"Arduino Uno")) is None  # not text: no name
    assert board_name(Port("/dev/ttyACM0", product=" \t\r\n ")) is None
    assert board_name(Port("/dev/ttyACM0", product="  Arduino   Uno  ")) == "Arduino Uno"


def test_the_port_is_found_by_each_oss_name(tmp_path):
    device = tmp_path / "ttyACM0"
    device.touch()
    link = tmp_path / "usb-Arduino_Uno_9553-if00"
    link.symlink_to(device)  # /dev/serial/by-id/... -> ../../ttyACM0
    board = Port(str(device))
    assert port_info(str(link), [Port("/dev/ttyS0"), board], platform="linux") is board
    assert port_info(str(device), [board], platform="linux") is board
    assert port_info(str(tmp_path / "ttyACM1"), [board], platform="linux") is None
    com = Port("COM12")
    assert port_info("com12", [Port("COM1"), com], platform="win32") is com
    assert port_info(r"\\.\COM12", [com], platform="win32") is com
    mac = Port("/dev/cu.usbmodem1101")
    assert port_info("/dev/tty.usbmodem1101", [mac], platform="darwin") is mac
    assert port_info("socket://localhost:7000", [board]) is None  # a URL is no local port


def test_the_machines_own_listing_is_asked_when_none_is_given(monkeypatch):
    monkeypatch.setattr(usb_identity.list_ports, "comports", lambda: [Port("COM7")])
    assert usb_identity.lookup_device_id("COM7") == "usb-2341-0043-95530343834351A0B1"

    def broken():
        raise OSError("no sysfs")
    monkeypatch.setattr(usb_identity.list_ports, "comports", broken)
    assert usb_identity.lookup_device_id("COM7") is None


def source_on(pty: PtyPort, serial_number: str | None) -> SerialSource:
    return SerialSource(pty.path, 115200, port_lookup=lambda url: Port(url, serial_number=serial_number))


def calibration_for(device: str) -> LiveCalibration:
    return LiveCalibration.load(device, None, lambda message: None)


def test_a_pty_has_no_usb_identity_and_is_its_port_name(pty_port):
    source = SerialSource(pty_port.path, 115200)  # the real list_ports: a pty is not listed
    try:
        assert source.usb_device_id is None
        assert source.device_name() == pty_port.path.rsplit("/", 1)[-1]
        assert source.former_device_names() == []
    finally:
        source.close()


def test_a_calibration_follows_its_board_across_ports_and_not_another_board(tmp_path, monkeypatch):
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path))
    first, second = PtyPort(), PtyPort()  # ttyACM0 and ttyACM1
    try:
        a = source_on(first, "BOARD-A")
        assert a.device_name() == "usb-2341-0043-BOARDA"
        cal = Calibration(device=a.device_name())
        cal.set_gyro_offset((0.01, 0.02, 0.03))
        store.save(cal)
        a.close()
        # the same board on the other port keeps its calibration
        moved = source_on(second, "BOARD-A")
        assert moved.device_name() == "usb-2341-0043-BOARDA"
        assert calibration_for(moved.device_name()).calibration.gyro_offset_radps == (0.01, 0.02, 0.03)
        moved.close()
        # another board on the first port gets none of it
        b = source_on(first, "BOARD-B")
        live = LiveCalibration.load(b.device_name(), None, lambda m: None, source=b)
        assert live.calibration is None
        assert live.describe() == "calibration of device 'usb-2341-0043-BOARDB': none (uncalibrated)"
        b.close()
        # the console names a board the OS names beside its id (its name bounded: usb_identity.board_name)
        named = SerialSource(first.path, 115200, port_lookup=lambda url: Port(url, serial_number="BOARD-A",
                                                                            product="Arduino\nUno"))
        live = LiveCalibration.load(named.device_name(), None, lambda m: None, source=named)
        assert live.describe().startswith("calibration of device 'usb-2341-0043-BOARDA' (Arduino Uno) (saved "), \
            live.describe()
        named.close()
    finally:
        first.close()
        second.close()


def test_a_file_saved_under_the_port_name_is_adopted_by_the_first_board_only(tmp_path, monkeypatch):
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path))
    pty = PtyPort()
    try:
        probe = source_on(pty, None)
        port_name = probe.port_name()  # (the pty's name: what a board's file was named before boards had ids)
        probe.close()
        old = Calibration(device=port_name, created_unix_s=1798110000.0)
        old.set_gyro_offset((0.04, 0.05, 0.06))
        old_path = store.save(old)
        a = source_on(pty, "BOARD-A")
        assert a.former_device_names() == [port_name]
        live = LiveCalibration.load(a.device_name(), None, lambda m: None, source=a)
        a.close()
        assert live.calibration.gyro_offset_radps == (0.04, 0.05, 0.06)
        assert live.calibration.device == "usb-2341-0043-BOARDA"
        line = live.describe()
        assert line == ("calibration of device 'usb-2341-0043-BOARDA' (saved 2026-12-24 11:00 UTC): gyro; moved from "
                        f"the file saved under the port name {port_name!r} to usb-2341-0043-BOARDA.json"), line
        assert json.loads((tmp_path / "calibration" / "usb-2341-0043-BOARDA.json").read_text())["device"] == \
            "usb-2341-0043-BOARDA"
        assert not old_path.exists() and old_path.with_name(old_path.name + ".migrated").exists()
        # the next board on that port finds no file of the port's any more
        b = source_on(pty, "BOARD-B")
        assert LiveCalibration.load(b.device_name(), None, lambda m: None, source=b).calibration is None
        b.close()
        # a board without a USB serial number is still its port's name: the old rule, unchanged
        store.save(old)
        plain = source_on(pty, None)
        assert plain.device_name() == port_name
        assert LiveCalibration.load(port_name, None, lambda m: None, source=plain).calibration is not None
        plain.close()
    finally:
        pty.close()


async def test_another_board_replugged_on_the_port_does_not_get_the_calibration(tmp_path, monkeypatch):
    """The port (a stable link, like /dev/serial/by-id... or ttyACM0) comes back with another board on
    it: its calibration is not applied to that one; the first board back, it is again."""
    import asyncio

    from gateway.sample import ImuSample
    from gateway.sources.base import SourceStatus

    from conftest import timeout_s

    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path))
    boards = ["BOARD-A"]  # what list_ports says is on the port now
    pty = PtyPort(link=tmp_path / "ttyACM0")
    source = SerialSource(pty.path, 115200, port_lookup=lambda url: Port(url, serial_number=boards[-1],
                                                                       product=f"Uno {boards[-1]}"))
    cal = Calibration(device=source.device_name())
    cal.set_gyro_offset((0.01, 0.02, 0.03))
    store.save(cal)
    said: list[str] = []
    live = LiveCalibration.load(source.device_name(), None, lambda m: None, source=source)
    live.say = said.append
    sample = ImuSample(t_s=0.0, accel_mps2=(0.0, 0.0, 9.8), gyro_radps=(0.0, 0.0, 0.0), mag_uT=(20.0, 0.0, -40.0))
    events = source.events()

    async def replug(board: str) -> None:
        pty.unplug()
        boards.append(board)
        pty.plug()
        async with asyncio.timeout(timeout_s(10)):
            async for event in events:
                if isinstance(event, SourceStatus) and event.state == "reconnected":
                    return

    try:
        live.observe(sample)
        assert live.applied_calibration() is live.calibration and live.calibration.gyro_offset_radps == (0.01, 0.02, 0.03)
        assert source.board_name() == "Uno BOARD-A"
        await replug("BOARD-B")
        assert source.board_identity() == "usb-2341-0043-BOARDB" and source.device_name() == "usb-2341-0043-BOARDA"
        assert source.board_name() is None  # (another board's name would not go with the first one's id)
        live.observe(sample)
        assert live.applied_calibration() is None
        assert said == ["calibration: another board (usb-2341-0043-BOARDB) is on the port: the calibration of "
                        "'usb-2341-0043-BOARDA' is not applied to it"]
        await replug("BOARD-A")
        assert source.board_name() == "Uno BOARD-A"
        live.observe(sample)
        assert live.applied_calibration() is live.calibration and live.calibration.gyro_offset_radps == (0.01, 0.02, 0.03)
        assert said[-1] == "calibration: board 'usb-2341-0043-BOARDA' is back: its calibration is applied again"
    finally:
        await events.aclose()
        source.close()
        pty.close()


async def test_hello_and_config_name_the_board_beside_its_id_and_match_the_schema(tmp_path, monkeypatch):
    """The wire carries `board`: {"id", "name"} (protocol/v1 BoardName) for a board the OS names, the
    name bounded before it is sent; null for a source without one (the simulator)."""
    import jsonschema
    from websockets.asyncio.client import connect

    from gateway.sources.simulated import SimulatorSource
    from gateway_harness import next_message, running_gateway

    from conftest import ROOT

    schema = json.loads((ROOT / "protocol" / "v1" / "messages.schema.json").read_text(encoding="utf-8"))

    def valid(message: dict) -> dict:
        jsonschema.Draft202012Validator({"$schema": schema["$schema"], "$defs": schema["$defs"],
                                         "$ref": f"#/$defs/{message['type']}"}).validate(message)
        return message

    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path))
    hostile = "Arduino Uno\x1b]0;owned\x07\u202e" + "!" * 300
    pty = PtyPort()
    source = SerialSource(pty.path, 115200, port_lookup=lambda url: Port(url, serial_number="BOARD-A", product=hostile))
    try:
        async with running_gateway(source) as gw, connect(gw.url) as ws:
            hello = valid(json.loads(await ws.recv()))
            assert hello["board"] == {"id": "usb-2341-0043-BOARDA", "name": board_name(Port("x", product=hostile))}
            assert hello["board"]["name"].startswith("Arduino Uno ]0;owned ") and len(hello["board"]["name"]) == 48
            await ws.send(json.dumps({"type": "set_filter", "name": "vqf"}))  # a config broadcast follows
            config = valid(await next_message(ws, lambda m: m["type"] == "config"))
            assert config["board"] == hello["board"]
    finally:
        source.close()
        pty.close()
    async with running_gateway(SimulatorSource("rest", 100.0)) as gw, connect(gw.url) as ws:
        assert valid(json.loads(await ws.recv()))["board"] is None
