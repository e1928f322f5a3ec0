"""find_boards (gateway/sources/autodetect.py) on ports given to it, as pyserial's list_ports describes them."""

from dataclasses import dataclass

from gateway.sources import autodetect
from gateway.sources.autodetect import find_boards, stable_path


@dataclass
class Port:  # the fields of serial.tools.list_ports_common.ListPortInfo that find_boards reads
    device: str
    vid: int | None
    description: str | None = ""


def test_arduinos_first_then_bridges_and_nothing_else(tmp_path):
    ports = [Port("/dev/ttyUSB0", 0x1A86, "USB Serial"), Port("/dev/ttyS0", None, "n/a"),
             Port("/dev/ttyACM1", 0x2A03, "Arduino Uno"), Port("/dev/ttyUSB1", 0x0403, "FT232R USB UART"),
             Port("/dev/ttyACM0", 0x2341, "Arduino Uno"), Port("/dev/ttyX", 0x046D, "a mouse")]
    assert find_boards(ports, by_id=str(tmp_path / "none")) == [
        ("/dev/ttyACM0", "Arduino Arduino Uno (/dev/ttyACM0)"),
        ("/dev/ttyACM1", "Arduino (arduino.org) Arduino Uno (/dev/ttyACM1)"),
        ("/dev/ttyUSB0", "WCH CH340 USB Serial (/dev/ttyUSB0)"),
        ("/dev/ttyUSB1", "FTDI FT232R USB UART (/dev/ttyUSB1)"),
    ]


def test_every_known_bridge_and_a_missing_description(tmp_path):
    none = str(tmp_path / "none")
    for vid, maker in autodetect.BRIDGE_VIDS.items():
        assert find_boards([Port("/dev/ttyUSB9", vid, None)], by_id=none) == [("/dev/ttyUSB9", f"{maker} (/dev/ttyUSB9)")]
    assert find_boards([], by_id=none) == []
    assert find_boards([Port("/dev/ttyS0", None)], by_id=none) == []


def test_a_by_id_link_is_preferred(tmp_path):
    """A board is reported by its /dev/serial/by-id name, which survives a replug."""
    device = tmp_path / "ttyACM0"
    device.touch()
    by_id = tmp_path / "by-id"
    by_id.mkdir()
    (by_id / "usb-Arduino_Uno_123-if00").symlink_to(device)
    (by_id / "usb-other-if00").symlink_to(tmp_path / "elsewhere")
    link = str(by_id / "usb-Arduino_Uno_123-if00")
    assert stable_path(str(device), str(by_id)) == link
    assert stable_path(str(tmp_path / "ttyUSB7"), str(by_id)) == str(tmp_path / "ttyUSB7")  # no link: itself
    assert find_boards([Port(str(device), 0x2341, "Arduino Uno")], by_id=str(by_id)) == [
        (link, f"Arduino Arduino Uno ({device})")]


def test_without_ports_given_it_asks_pyserial(monkeypatch):
    monkeypatch.setattr(autodetect.list_ports, "comports", lambda: [Port("/dev/ttyACM5", 0x2341, "Uno")])
    assert find_boards(by_id="/nonexistent") == [("/dev/ttyACM5", "Arduino Uno (/dev/ttyACM5)")]


def test_windows_and_macos_port_names(tmp_path):
    none = str(tmp_path / "none")
    windows = [Port("COM1", None, "Communications Port (COM1)"), Port("COM3", 0x2341, "Arduino Uno (COM3)"),
               Port("COM12", 0x1A86, "USB-SERIAL CH340 (COM12)")]
    assert find_boards(windows, by_id=none, platform="win32") == [
        ("COM3", "Arduino Arduino Uno (COM3)"), ("COM12", "WCH CH340 USB-SERIAL CH340 (COM12)")]
    macos = [Port("/dev/cu.usbmodem1101", 0x2341, "Arduino Uno"), Port("/dev/tty.usbserial-1420", 0x0403, "FT232R"),
             Port("/dev/cu.Bluetooth-Incoming-Port", None, "n/a")]
    assert find_boards(macos, by_id=none, platform="darwin") == [
        ("/dev/cu.usbmodem1101", "Arduino Arduino Uno (/dev/cu.usbmodem1101)"),
        ("/dev/cu.usbserial-1420", "FTDI FT232R (/dev/cu.usbserial-1420)")]  # the cu.* twin, never tty.*
    assert autodetect.callout_device("/dev/tty.usbmodem1", "linux") == "/dev/tty.usbmodem1"  # only macOS maps
