"""Port names and paths of every OS: spec parsing, a port's name, the reason a port did not open
(each OS's own error), and file names valid on Windows too."""

from __future__ import annotations

import errno

import pytest
import serial

from gateway.calibration import store
from gateway.outputs.recordings_dir import RECORDING_NAME, recording_name
from gateway.portable_names import is_windows_device_name, portable_stem
from gateway.sources import SourceError, kind_of, open_source
from gateway.sources.base import split_at
from gateway.sources.port_errors import BUSY, DENIED, MISSING, open_problem
from gateway.sources.serial_port import SerialSource, why_not_opened


@pytest.mark.parametrize("spec, port, baud", [
    ("serial:COM3@115200", "COM3", "115200"),
    ("serial:COM3", "COM3", None),
    (r"serial:\\.\COM12@1000000", r"\\.\COM12", "1000000"),
    ("serial:/dev/cu.usbmodem1101@115200", "/dev/cu.usbmodem1101", "115200"),
    ("serial:/dev/serial/by-id/usb-Arduino__www.arduino.cc__0043_95530343834351A0B1-if00@115200",
     "/dev/serial/by-id/usb-Arduino__www.arduino.cc__0043_95530343834351A0B1-if00", "115200"),
])
def test_serial_specs_of_every_os(spec, port, baud):
    assert kind_of(spec) == "serial"
    assert split_at(spec.removeprefix("serial:")) == (port, baud)
    with pytest.raises(SourceError) as caught:  # (none of them exists here): the port named as given
        open_source(spec)
    assert str(caught.value).startswith(f"serial: cannot open {port}: ")


def test_a_windows_path_in_a_replay_spec():
    spec = r"replay:C:\Users\me\imuscope\recordings\20261224-101500-main.csv@2"
    assert kind_of(spec) == "replay"
    with pytest.raises(SourceError) as caught:
        open_source(spec)
    assert r"C:\Users\me\imuscope\recordings\20261224-101500-main.csv" in str(caught.value)


@pytest.mark.parametrize("url, name", [("COM3", "COM3"), (r"\\.\COM12", "COM12"), ("/dev/cu.usbmodem1101",
                                       "cu.usbmodem1101"), ("/dev/ttyACM0", "ttyACM0")])
def test_a_ports_name(url, name):
    source = SerialSource.__new__(SerialSource)  # (the name alone: no port is opened)
    source.url, source.kind, source.usb_device_id = url, "serial", None  # (a port without a USB serial number)
    assert source.port_name() == name and source.device_name() == name


# what pyserial raises on each OS (serialwin32 / serialposix), for a port another program holds
WINDOWS_BUSY = serial.SerialException("could not open port 'COM3': PermissionError(13, 'Access is denied.', None, 5)")
WINDOWS_MISSING = serial.SerialException(
    "could not open port 'COM9': FileNotFoundError(2, 'The system cannot find the file specified.', None, 2)")
MACOS_BUSY = serial.SerialException(errno.EBUSY, "could not open port /dev/cu.usbmodem1101: [Errno 16] Resource busy: "
                                                 "'/dev/cu.usbmodem1101'")
LINUX_BUSY = serial.SerialException(errno.EBUSY, "could not open port /dev/ttyACM0: [Errno 16] Device or resource busy: "
                                                 "'/dev/ttyACM0'")
LINUX_LOCKED = serial.SerialException(errno.EAGAIN, "Could not exclusively lock port /dev/ttyACM0: [Errno 11] Resource "
                                                    "temporarily unavailable")
LINUX_DENIED = serial.SerialException(errno.EACCES, "could not open port /dev/ttyACM0: [Errno 13] Permission denied: "
                                                    "'/dev/ttyACM0'")


@pytest.mark.parametrize("exc, platform, problem", [
    (WINDOWS_BUSY, "win32", BUSY), (WINDOWS_MISSING, "win32", MISSING), (MACOS_BUSY, "darwin", BUSY),
    (LINUX_BUSY, "linux", BUSY), (LINUX_LOCKED, "linux", BUSY), (LINUX_DENIED, "linux", DENIED),
])
def test_each_oss_error_for_a_port(exc, platform, problem):
    assert open_problem(exc, platform) == problem


@pytest.mark.parametrize("exc", [WINDOWS_BUSY, MACOS_BUSY, LINUX_BUSY, LINUX_LOCKED])
def test_a_held_port_names_the_likely_holder_in_one_line(exc):
    from gateway.device.flash import describe_open_error
    text = why_not_opened("COM3", exc)
    assert text == "in use by another program (the Arduino IDE's serial monitor, another imuscope?): close it first"
    assert describe_open_error("COM3", exc).startswith("COM3 is in use by another program (the Arduino IDE's")


def test_recording_names_are_valid_on_every_os():
    name = recording_name("COM3:main/x", "mcap", 1_800_000_000.0)
    assert ":" not in name and "/" not in name and RECORDING_NAME.fullmatch(name)
    for reserved in ("NUL.csv", "con.mcap", "COM3.csv", "lpt1.x.csv", "aux.csv"):
        assert RECORDING_NAME.fullmatch(reserved) is None, reserved  # a client cannot name a device
    for fine in ("CONSOLE.csv", "nul1.csv", "com.csv", "20261224-101500-COM3.csv"):
        assert RECORDING_NAME.fullmatch(fine), fine


def test_calibration_file_names_are_valid_on_every_os():
    assert store.file_name("CON") == "_CON.json" and store.file_name("com3") == "_com3.json"
    assert store.file_name("nul.board") == "_nul.board.json"
    assert store.file_name("board:1") == "board_1.json" and store.file_name("board.") == "board.json"
    assert store.file_name("imu-a33-gd7-m3c") == "imu-a33-gd7-m3c.json"
    assert is_windows_device_name("Lpt9") and not is_windows_device_name("lpt10")
    assert portable_stem("prn") == "_prn" and portable_stem("printer") == "printer"
