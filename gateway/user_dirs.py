"""Where imuscope keeps a user's files on each OS: recordings (data) and calibrations (config).

platformdirs gives each OS's answer (appauthor off, not roaming):

    Linux, BSD  data: $XDG_DATA_HOME/imuscope (else ~/.local/share/imuscope)
                config: $XDG_CONFIG_HOME/imuscope (else ~/.config/imuscope)
    macOS       both: ~/Library/Application Support/imuscope
    Windows     both: %LOCALAPPDATA%\\imuscope (C:\\Users\\NAME\\AppData\\Local\\imuscope)

On Linux that is what imuscope always used; an XDG variable that is not an absolute path is ignored,
as the XDG spec says. Earlier versions used the Linux paths on every OS: where a folder is found
only there (`found_dir`), it is still used, so nothing saved before goes missing.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import platformdirs

APP = "imuscope"
XDG = {"data": ("XDG_DATA_HOME", (".local", "share")), "config": ("XDG_CONFIG_HOME", (".config",))}


def xdg_dir(kind: str) -> Path:
    """The XDG answer for `kind` ("data" or "config"): the Linux one, and what every OS had before."""
    variable, fallback = XDG[kind]
    value = os.environ.get(variable, "")
    base = Path(value) if value and os.path.isabs(value) else Path.home().joinpath(*fallback)
    return base / APP


def user_dir(kind: str, platform: str = sys.platform) -> Path:
    """This OS's folder for `kind` ("data" or "config")."""
    if platform not in ("win32", "darwin"):
        return xdg_dir(kind)  # (platformdirs' Unix answer, with the XDG rule for relative values)
    dirs = platformdirs.PlatformDirs(APP, appauthor=False)
    return Path(dirs.user_data_dir if kind == "data" else dirs.user_config_dir)


def found_dir(kind: str, name: str) -> Path:
    """`user_dir(kind) / name`, unless only the older XDG place has that folder: then that one."""
    here = user_dir(kind) / name
    before = xdg_dir(kind) / name
    return before if before != here and not here.exists() and before.is_dir() else here
