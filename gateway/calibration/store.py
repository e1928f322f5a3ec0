"""Per-device calibration files.

Where: ``<dir>/<device-id>.json`` with ``<dir>`` =
``$IMUSCOPE_CONFIG_DIR/calibration`` if IMUSCOPE_CONFIG_DIR is set, else ``calibration`` in this
OS's config folder (gateway/user_dirs.py: on Linux ``$XDG_CONFIG_HOME/imuscope/calibration``, else
``~/.config/imuscope/calibration``; macOS ``~/Library/Application Support/imuscope/calibration``;
Windows ``%LOCALAPPDATA%\\imuscope\\calibration``); or any path given explicitly. Characters
other than letters, digits, ``.``, ``_`` and ``-`` in the id become ``_`` in the file name, a
name Windows keeps for a device (``CON``, ``NUL``, ``COM3``...) gets a leading ``_`` and trailing
dots go, so the name is valid on every OS; the file keeps the real id and `load` checks it (a file
of another device is refused).

Writing is atomic: the JSON goes to a temporary file in the same directory, is flushed and
fsync'ed, then `os.replace`d over the target. A calibration already there is never lost: it is
first copied to ``<name>.json.1`` (one backup; an older backup is replaced), and the target stays
in place until the new file takes its name.

A board on a serial port is known by its USB identity (`usb-VVVV-PPPP-SERIAL`,
gateway/sources/usb_identity.py) when the port has a serial number, else by the port's name. A file
saved under the port's name before (``ttyACM0.json``, ``COM3.json``) is adopted by the first board
with a USB identity that opens that port (`adopt`): written under the board's id, the old one renamed
``<name>.json.migrated``, so it is never applied to another board on that port.

Device id (`device_id_from_info`): for the serial protocol the INFO chip ids (accelerometer
id, gyro WHO_AM_I, magnetometer id) plus the USB serial number when the port reports one, e.g.
``imu-a33-gd7-m3c-sn95530343834351A0B1``. The chip ids alone are the same for every such
board: give a name (``--device NAME``) when you have more than one.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from pathlib import Path

import numpy as np

from ..serve import wire
from ..small_files import read_small_text
from ..portable_names import portable_stem
from ..user_dirs import found_dir
from .apply import Calibration
from .errors import CalibrationError

ENV_DIR = "IMUSCOPE_CONFIG_DIR"


def default_dir() -> Path:
    env = os.environ.get(ENV_DIR)
    if env:
        return Path(env).expanduser() / "calibration"
    return found_dir("config", "calibration")


def file_name(device_id: str) -> str:
    if not isinstance(device_id, str) or not device_id.strip():
        raise CalibrationError("device id must be a non-empty name")
    name = portable_stem(re.sub(r"[^A-Za-z0-9._-]", "_", device_id.strip()))  # (CON -> _CON, on Windows too)
    if name.strip(".") == "":
        raise CalibrationError(f"device id {device_id!r} is not usable as a file name")
    return name + ".json"


def device_path(device_id: str, directory: str | os.PathLike | None = None) -> Path:
    return Path(directory if directory is not None else default_dir()) / file_name(device_id)


def chips_of(info) -> str:
    """The sensors' ids in a serial protocol InfoFrame (duck-typed: .accel.id, .gyro.whoami, .mag.id), e.g.
    `a33-gd7-m48` (LSM303DLHC accelerometer and magnetometer, L3GD20H gyro; a sensor not found: 00).
    Boards of one make share them; a board with other sensors (an L3GD20, gd4) differs."""
    return f"a{info.accel.id & 0xFF:02x}-g{info.gyro.whoami & 0xFF:02x}-m{info.mag.id & 0xFF:02x}"


def device_id_from_info(info, usb_serial: str | None = None) -> str:
    """An id from a serial protocol InfoFrame (duck-typed: .accel.id, .gyro.whoami, .mag.id)."""
    parts = ["imu-" + chips_of(info)]
    if usb_serial:
        parts.append("sn" + re.sub(r"[^A-Za-z0-9]", "", str(usb_serial)))
    return "-".join(parts)


def backup_path(path: Path) -> Path:
    return path.with_name(path.name + ".1")


def save(cal: Calibration, path: str | os.PathLike | None = None,
         directory: str | os.PathLike | None = None) -> Path:
    """Writes cal (to `path`, else its device file in `directory`); returns the path written."""
    target = Path(path) if path is not None else device_path(cal.device, directory)
    text = json.dumps(cal.to_json(), indent=2) + "\n"
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        if target.exists():
            _write_atomic(backup_path(target), target.read_bytes())
        _write_atomic(target, text.encode("utf-8"))
    except OSError as exc:
        raise CalibrationError(f"{target}: cannot write: {exc.strerror or exc}") from None
    return target


def _write_atomic(target: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix="." + target.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load(path: str | os.PathLike, device: str | None = None) -> Calibration:
    """Reads a calibration file; CalibrationError naming the file for anything wrong."""
    path = Path(path)
    try:
        text = read_small_text(path)
    except FileNotFoundError:
        raise CalibrationError(f"{path}: no such calibration file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationError(f"{path}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        data = wire.loads(text)  # strict JSON (no NaN), bounded depth: a hostile file is one line too
    except wire.WireError as exc:
        raise CalibrationError(f"{path}: not valid JSON ({exc}): not an imuscope calibration file") from None
    try:
        with np.errstate(all="raise"):  # numpy's warnings (a huge matrix) become this one line
            cal = Calibration.from_json(data)
    except CalibrationError as exc:
        raise CalibrationError(f"{path}: {exc}") from None
    except FloatingPointError as exc:
        raise CalibrationError(f"{path}: numbers too large to compute with ({exc}): not a calibration "
                               "of this board") from None
    if device is not None and cal.device != device:
        raise CalibrationError(f"{path}: belongs to device {cal.device!r}, not {device!r}")
    return cal


MIGRATED_SUFFIX = ".migrated"


def adopt(former: str, device: str, directory: str | os.PathLike | None = None) -> tuple[Calibration, str] | None:
    """The calibration saved under `former` (a port's name), now `device`'s: written to `device`'s file
    and the old file renamed `<name>.json.migrated` (None if `former` has no file). Returns it and a
    note for the console line; a folder that cannot be written keeps the old file and says so."""
    old = device_path(former, directory)
    if not old.exists():
        return None
    cal = load(old, device=former)
    cal.device = device
    try:
        new = save(cal, directory=directory)
        os.replace(old, old.with_name(old.name + MIGRATED_SUFFIX))
    except (CalibrationError, OSError) as exc:
        return cal, f"from the file saved under the port name {former!r} (not moved: {exc})"
    return cal, f"moved from the file saved under the port name {former!r} to {new.name}"


def load_device(device_id: str, directory: str | os.PathLike | None = None) -> Calibration | None:
    """The device's calibration, or None if it has none yet."""
    path = device_path(device_id, directory)
    if not path.exists():
        return None
    return load(path, device=device_id)
