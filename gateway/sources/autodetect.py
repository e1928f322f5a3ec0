"""Finds a connected Arduino (or a common USB-serial bridge) with pyserial's list_ports, on every OS.

pyserial names the ports as each OS does: `COM3` on Windows, `/dev/cu.usbmodem1101` or
`/dev/cu.usbserial-1420` on macOS, `/dev/ttyACM0` or `/dev/ttyUSB0` on Linux. On macOS a `tty.*`
name is turned into its `cu.*` twin (opening `tty.*` waits for a carrier the board never raises).
Where /dev/serial/by-id exists (Linux), a board is named by its link there, which survives a replug.
The boards are told apart by USB VID, as before.
"""

from __future__ import annotations

import os
import sys

from serial.tools import list_ports

ARDUINO_VIDS = {0x2341: "Arduino", 0x2A03: "Arduino (arduino.org)"}
BRIDGE_VIDS = {
    0x1A86: "WCH CH340",
    0x0403: "FTDI",
    0x10C4: "Silicon Labs CP210x",
    0x067B: "Prolific PL2303",
}


BY_ID_DIR = "/dev/serial/by-id"


def stable_path(device: str, by_id: str = BY_ID_DIR) -> str:
    """The /dev/serial/by-id link that points at `device`, if there is one (survives replugs)."""
    try:
        for name in sorted(os.listdir(by_id)):
            link = os.path.join(by_id, name)
            if os.path.realpath(link) == os.path.realpath(device):
                return link
    except OSError:
        pass
    return device


def callout_device(device: str, platform: str = sys.platform) -> str:
    """macOS: `/dev/tty.X` -> `/dev/cu.X` (the callout device opens at once); any other name as it is."""
    if platform == "darwin" and device.startswith("/dev/tty."):
        return "/dev/cu." + device[len("/dev/tty."):]
    return device


def find_boards(ports=None, by_id: str = BY_ID_DIR, platform: str = sys.platform) -> list[tuple[str, str]]:
    """[(path, description)] of likely boards, genuine Arduinos first. `ports`: pyserial's
    ListPortInfo-like objects (device, vid, description); default: the ports this machine has."""
    found = []
    for port in ports if ports is not None else list_ports.comports():
        vid = getattr(port, "vid", None)
        if vid in ARDUINO_VIDS:
            rank, maker = 0, ARDUINO_VIDS[vid]
        elif vid in BRIDGE_VIDS:
            rank, maker = 1, BRIDGE_VIDS[vid]
        else:
            continue
        label = f"{maker} {port.description or ''}".strip()
        device = callout_device(port.device, platform)
        named = label if f"({device})" in label else f"{label} ({device})"  # (Windows' say "... (COM3)")
        found.append((rank, stable_path(device, by_id), named))
    return [(path, label) for _, path, label in sorted(found)]
