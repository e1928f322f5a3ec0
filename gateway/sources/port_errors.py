"""Why a serial port did not open, told from each OS's own error (pyserial passes it on).

    Linux    busy: EBUSY ("Device or resource busy", a program that opened it exclusively, as the
             Arduino IDE's serial monitor does) or EAGAIN from pyserial's exclusive lock;
             EACCES: not in the `dialout` group
    macOS    busy: EBUSY ("Resource busy")
    Windows  busy: "Access is denied." (winerror 5): Windows lets one program open a COM port, so
             this is nearly always another program holding it; missing: "The system cannot find
             the file specified."
"""

from __future__ import annotations

import errno
import sys

BUSY, MISSING, DENIED, NOT_SERIAL = "busy", "missing", "denied", "not serial"
HOLDER = "the Arduino IDE's serial monitor, another imuscope"  # the likely cause, named in the message
IN_USE = f"in use by another program ({HOLDER}?): close it first"
PERMISSION = {"linux": "sudo usermod -aG dialout $USER, then log in again",
              "darwin": "check the device's permissions", "win32": "check the device's permissions"}


def open_problem(exc: Exception, platform: str = sys.platform) -> str | None:
    """BUSY, MISSING, DENIED, NOT_SERIAL, or None when the error says nothing this module knows."""
    text = str(exc)
    code = getattr(exc, "errno", None)
    if platform == "win32" or "Access is denied" in text or "cannot find the file" in text:
        if "Access is denied" in text or "PermissionError" in text:
            return BUSY
        if "cannot find the file" in text or "FileNotFoundError" in text:
            return MISSING
    if code == errno.ENOENT or "No such file" in text:
        return MISSING
    if "exclusively lock" in text or code in (errno.EBUSY, errno.EAGAIN) or "Resource busy" in text \
            or "resource busy" in text:
        return BUSY
    if code == errno.EACCES or "Permission denied" in text:
        return DENIED
    if "Inappropriate ioctl" in text or code == errno.ENOTTY:
        return NOT_SERIAL
    return None


def permission_advice(platform: str = sys.platform) -> str:
    return PERMISSION.get("linux" if platform.startswith("linux") else platform, PERMISSION["linux"])
