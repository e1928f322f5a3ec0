"""Which board is behind a serial port: its USB identity (vendor id, product id, serial number) as
pyserial's list_ports reports it on every OS, so a calibration follows the board, not the port name.

`usb_device_id(url)` is `usb-VVVV-PPPP-SERIAL` (hex ids, the serial number's letters and digits), e.g.
`usb-2341-0043-95530343834351A0B1`, or None when the port reports no serial number (a pty, a
`socket://` URL, many CH340 clones): then the port's name is all that tells boards apart.

`board_name(port)` is a name a person recognises for the board, from what the OS says of the USB
device (its product name, else the port's description without Windows' ` (COM3)`), e.g. `Arduino Uno`
or `FTDI FT232R USB UART`; None when the OS says nothing but the port's own name. The OS (and the
board's USB descriptors, which anyone can program) is a peer: the name is cut to NAME_MAX_CHARS,
control, format and separator characters become spaces, runs of spaces one.

The port is matched by its device name as each OS gives it: `COM3` (any case, also `\\\\.\\COM3`)
on Windows; on Linux and macOS the real path behind a link (`/dev/serial/by-id/...` is a link to
`/dev/ttyACM0`), and macOS' `tty.X` / `cu.X` twins as one.
"""

from __future__ import annotations

import os
import re
import sys
import unicodedata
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


NAME_MAX_CHARS = 48  # (also the wire schema's maxLength of a board's name: protocol/v1 BoardName)
_NO_NAME = {"n/a", "none", "unknown", "?"}
_COMPANY = re.compile(r"[,\s]+(inc|llc|ltd|limited|co|corp|corporation|gmbh|ag|bv|srl)\.?$", re.I)


def clean_name(text: object, limit: int = NAME_MAX_CHARS) -> str | None:
    """`text` as one bounded line of printable characters, None when nothing (or only 'n/a') is left."""
    if not isinstance(text, str):
        return None
    text = "".join(" " if unicodedata.category(ch)[0] in "CZ" else ch for ch in text[:1000])
    text = " ".join(text.split())
    if not text or text.lower() in _NO_NAME:
        return None
    return text if len(text) <= limit else text[:limit - 1].rstrip() + "\u2026"


def _maker(manufacturer: str | None) -> str | None:
    """`Arduino (www.arduino.cc)` -> `Arduino`, `Silicon Labs, Inc.` -> `Silicon Labs`."""
    if manufacturer is None:
        return None
    return clean_name(_COMPANY.sub("", re.sub(r"\s*\([^)]*\)", " ", manufacturer)))


def board_name(port) -> str | None:
    """What a person calls the board on a list_ports entry (see the module's text), None: no such name."""
    if port is None:
        return None
    device = getattr(port, "device", None)
    own = {n.lower() for n in (device, getattr(port, "name", None)) if isinstance(n, str)}
    own |= {re.split(r"[\\/]", n)[-1] for n in own}
    product = clean_name(getattr(port, "product", None), 200)
    if product is not None and product.lower() not in own:
        maker = _maker(clean_name(getattr(port, "manufacturer", None), 200))
        if maker is not None and maker.split()[0].lower() not in product.lower():
            product = f"{maker} {product}"  # `FT232R USB UART` says less than `FTDI FT232R USB UART`
        return clean_name(product)
    description = clean_name(getattr(port, "description", None), 200)
    if description is None:
        return None
    description = re.sub(r"\s*\((com\d+|/dev/[^)]*|tty[^)]*|cu\.[^)]*)\)$", "", description, flags=re.I)
    return None if not description or description.lower() in own else clean_name(description)


def lookup_device_id(url: str, lookup: PortLookup | None = None) -> str | None:
    """The USB device id of the board on `url` (lookup: injectable for tests; default list_ports)."""
    return usb_device_id((lookup or port_info)(url))


__all__ = ["NAME_MAX_CHARS", "PortLookup", "board_name", "clean_name", "lookup_device_id", "port_info", "usb_device_id"]
