"""Which board is behind a serial port: its USB identity (vendor id, product id, serial number) as
pyserial's list_ports reports it on every OS, so a calibration follows the board, not the port name.

`usb_device_id(url)` is `usb-VVVV-PPPP-SERIAL` (hex ids, the serial number's letters and digits), e.g.
`usb-2341-0043-95530343834351A0B1`, or None when the port reports no serial number (a pty, a
`socket://` URL, many CH340 clones): then the port's name is all that tells boards apart.

The port is matched by its device name as each OS gives it: `COM3` (any case, also `\\\\.\\COM3`)
on Windows; on Linux and macOS the real path behind a link (`/dev/serial/by-id/...` is a link to
`/dev/ttyACM0`), and macOS' `tty.X` / `cu.X` twins as one.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Callable, Iterable

from serial.tools import list_ports

PortLookup = Callable[[str], object | None]  # url -> a ListPortInfo-like object (device, vid, pid, serial_number)


def _key(device: str, platform: str) -> str:
    if platform == "win32":
        return re.sub(r"^\\\\\.\\", "", device).upper()
    path = os.path.realpath(device) if device.startswith("/") else device
    if platform == "darwin":
        path = re.sub(r"^/dev/tty\.", "/dev/cu.", path)
    return path


def port_info(url: str, ports: Iterable | None = None, platform: str = sys.platform):
    """The list_ports entry of the port `url` names (None: not a local port, or not listed)."""
    if "://" in url:
        return None
    try:
        listed = list(ports) if ports is not None else list_ports.comports()
    except (OSError, ValueError):  # (a machine whose port listing fails: no identity, not a crash)
        return None
    key = _key(url, platform)
    for port in listed:
        device = getattr(port, "device", None)
        if isinstance(device, str) and _key(device, platform) == key:
            return port
    return None


def usb_device_id(port) -> str | None:
    """`usb-VVVV-PPPP-SERIAL` of a list_ports entry with a USB serial number, else None."""
    if port is None:
        return None
    serial_number = getattr(port, "serial_number", None)
    vid, pid = getattr(port, "vid", None), getattr(port, "pid", None)
    if not isinstance(serial_number, str) or not isinstance(vid, int) or not isinstance(pid, int):
        return None
    cleaned = re.sub(r"[^A-Za-z0-9]", "", serial_number)[:64]
    if not cleaned:
        return None
    return f"usb-{vid & 0xFFFF:04x}-{pid & 0xFFFF:04x}-{cleaned}"


def lookup_device_id(url: str, lookup: PortLookup | None = None) -> str | None:
    """The USB device id of the board on `url` (lookup: injectable for tests; default list_ports)."""
    return usb_device_id((lookup or port_info)(url))


__all__ = ["PortLookup", "lookup_device_id", "port_info", "usb_device_id"]
