"""File names that are valid on Linux, macOS and Windows.

Windows refuses `\\ / : * ? " < > |` and control characters in a name, a name that ends in a dot
or a space, and the device names CON, PRN, AUX, NUL, COM0-COM9 and LPT0-LPT9 as the part before
the first dot, in any case (`nul.csv` opens the null device). imuscope's own names use only
letters, digits, `_`, `-` and `.`; this module keeps them off the reserved names.
"""

from __future__ import annotations

import re

# the part of a name before its first dot that Windows keeps for devices (a regex, any case)
WINDOWS_DEVICE = r"(?i:con|prn|aux|nul|com[0-9]|lpt[0-9])"
_DEVICE_STEM = re.compile(WINDOWS_DEVICE + r"(?:\..*)?", re.DOTALL)


def is_windows_device_name(name: str) -> bool:
    """Whether Windows takes `name` (`NUL`, `con.json`, `com3.x.csv`) for a device."""
    return _DEVICE_STEM.fullmatch(name) is not None


def portable_stem(stem: str) -> str:
    """`stem` made safe as the start of a file name on every OS: a device name gets a leading `_`,
    a trailing dot or space goes. (Callers have already kept only safe characters.)"""
    stem = stem.rstrip(". ")
    return "_" + stem if is_windows_device_name(stem) else stem
