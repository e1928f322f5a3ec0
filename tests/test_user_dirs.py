"""Per-OS folders (gateway/user_dirs.py): the XDG answer on Linux, platformdirs' on macOS and Windows,
and an older folder in the XDG place still found."""

from __future__ import annotations

from pathlib import Path

import pytest
from platformdirs.macos import MacOS

from gateway import user_dirs
from gateway.calibration import store


@pytest.fixture
def home(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))
    for variable in ("XDG_DATA_HOME", "XDG_CONFIG_HOME", "IMUSCOPE_CONFIG_DIR"):
        monkeypatch.delenv(variable, raising=False)
    return tmp_path


def test_linux_keeps_the_xdg_paths(home, monkeypatch):
    assert user_dirs.user_dir("data", "linux") == home / ".local" / "share" / "imuscope"
    assert user_dirs.user_dir("config", "linux") == home / ".config" / "imuscope"
    monkeypatch.setenv("XDG_CONFIG_HOME", str(home / "xdg"))
    assert user_dirs.user_dir("config", "linux") == home / "xdg" / "imuscope"
    monkeypatch.setenv("XDG_CONFIG_HOME", "not/absolute")
    assert user_dirs.user_dir("config", "linux") == home / ".config" / "imuscope"


def test_macos_uses_application_support(home, monkeypatch):
    monkeypatch.setattr(user_dirs.platformdirs, "PlatformDirs", MacOS)
    support = home / "Library" / "Application Support" / "imuscope"
    assert user_dirs.user_dir("data", "darwin") == support and user_dirs.user_dir("config", "darwin") == support


def test_a_folder_only_in_the_old_xdg_place_is_still_found(home, monkeypatch):
    monkeypatch.setattr(user_dirs, "user_dir", lambda kind, platform="darwin": home / "Library" / "AS" / "imuscope")
    assert user_dirs.found_dir("config", "calibration") == home / "Library" / "AS" / "imuscope" / "calibration"
    old = home / ".config" / "imuscope" / "calibration"
    old.mkdir(parents=True)
    (old / "board.json").write_text("{}")
    assert user_dirs.found_dir("config", "calibration") == old  # a calibration saved before is not lost
    assert store.default_dir() == old
    new = home / "Library" / "AS" / "imuscope" / "calibration"
    new.mkdir(parents=True)
    assert user_dirs.found_dir("config", "calibration") == new  # once the new one exists, it wins


def test_windows_asks_platformdirs(monkeypatch):
    class FakeWindows:
        def __init__(self, app, appauthor):
            assert (app, appauthor) == ("imuscope", False)
            self.user_data_dir = self.user_config_dir = r"C:\Users\me\AppData\Local\imuscope"
    monkeypatch.setattr(user_dirs.platformdirs, "PlatformDirs", FakeWindows)
    assert str(user_dirs.user_dir("data", "win32")) == r"C:\Users\me\AppData\Local\imuscope"
    assert isinstance(user_dirs.user_dir("config", "win32"), Path)
