"""A device's noise settings, beside its calibration: `<calibration dir>/<device>.noise.json`, written by
`imuscope noise RECORDING --apply --device NAME` from a noise report (the figures and the filter
parameters the noise implies), and taken back with `imuscope noise --undo --device NAME` (the one before
is kept as `.noise.json.1` and comes back; with none before, the file goes).

The gateway reads it at start for the device it runs (one console line, `/healthz` `noise_settings`,
the `noise_settings` of `config`): the filters are built with the parameters it sets
(gateway/filters/noise_params.py), unless `--no-noise-settings`. A file that is not one, or holds a
value no filter may take, is one warning line: the filters keep their defaults. The dashboard's undo
(`set_aside`) renames the file to `.noise.json.undone` (recoverable: rename it back) and the filters
go back to their defaults.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from ..filters.noise_params import NoiseParameterError, applied_values
from ..serve import wire
from ..small_files import read_small_text
from . import store
from .errors import CalibrationError

SUFFIX = ".noise.json"
UNDONE = ".undone"  # what the dashboard's undo renames the file to
VERSION = 1
LATEST_UNIX_S = 4102444800  # 2100: a later creation time is not one (as the calibration files check)


def path_for(device: str, directory: str | os.PathLike | None = None) -> Path:
    cal = store.device_path(device, directory)
    return cal.with_name(cal.name.removesuffix(".json") + SUFFIX)


def from_report(device: str, report: dict) -> dict:
    summary = {name: {k: v for k, v in sensor["summary"].items() if not isinstance(v, dict)}
               for name, sensor in report["sensors"].items()}
    return {"version": VERSION, "device": device, "created_unix_s": round(time.time(), 3),
            "recording": report.get("source", ""), "duration_s": report["duration_s"], "rate_hz": report["rate_hz"],
            "figures": summary,
            "parameters": {p["parameter"]: p["implied"] for p in report["filter_parameters"]
                           if p["implied"] is not None},
            "defaults": {p["parameter"]: p["current"] for p in report["filter_parameters"]}}


def save(settings: dict, directory: str | os.PathLike | None = None) -> Path:
    """Writes the settings (the previous file, if any, becomes the `.1` backup); returns the path."""
    target = path_for(settings["device"], directory)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        if target.exists():
            store._write_atomic(store.backup_path(target), target.read_bytes())
        else:
            store.backup_path(target).unlink(missing_ok=True)  # undo then removes the file
        store._write_atomic(target, (json.dumps(settings, indent=2) + "\n").encode("utf-8"))
    except OSError as exc:
        raise CalibrationError(f"{target}: cannot write: {exc.strerror or exc}") from None
    return target


def undo(device: str, directory: str | os.PathLike | None = None) -> str:
    """Takes the last --apply back; says what happened (CalibrationError if there is nothing to undo)."""
    target = path_for(device, directory)
    backup = store.backup_path(target)
    try:
        if backup.exists():
            os.replace(backup, target)
            return f"restored the previous noise settings of device {device!r} ({target})"
        if target.exists():
            target.unlink()
            return f"removed the noise settings of device {device!r} ({target})"
    except OSError as exc:
        raise CalibrationError(f"{target}: cannot undo: {exc.strerror or exc}") from None
    raise CalibrationError(f"device {device!r} has no noise settings to undo ({target})")


def load(device: str, directory: str | os.PathLike | None = None) -> dict | None:
    """The device's noise settings, or None; CalibrationError (one line) for a file that is not one."""
    target = path_for(device, directory)
    try:
        text = read_small_text(target)
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationError(f"{target}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        data = wire.loads(text)
    except wire.WireError as exc:
        raise CalibrationError(f"{target}: not valid JSON ({exc})") from None
    if not isinstance(data, dict) or data.get("version") != VERSION or data.get("device") != device or \
            not isinstance(data.get("parameters"), dict):
        raise CalibrationError(f"{target}: not the noise settings of device {device!r}")
    try:
        applied_values(data["parameters"])
    except NoiseParameterError as exc:
        raise CalibrationError(f"{target}: {exc}") from None
    return data


def applied(settings: dict | None) -> dict[str, float]:
    """The values of loaded settings (`load`) the filters take; {} for None."""
    return {} if settings is None else applied_values(settings["parameters"])


def summary(settings: dict | None) -> dict | None:
    """What a viewer is shown of loaded settings: which device, when, from which recording, and the
    values the filters took (no path)."""
    if settings is None:
        return None
    created = settings.get("created_unix_s")
    recording = settings.get("recording")
    return {"device": settings["device"],
            "created_unix_s": float(created) if isinstance(created, (int, float)) and not isinstance(created, bool)
            and 0 <= created <= LATEST_UNIX_S else None,
            "recording": recording[-200:] if isinstance(recording, str) else "",
            "applied": applied(settings)}


def set_aside(device: str, directory: str | os.PathLike | None = None) -> Path:
    """The dashboard's undo: renames the file to `.noise.json.undone` (an older one there is replaced);
    returns the new path. CalibrationError (one line) if there is no file or it cannot be renamed."""
    target = path_for(device, directory)
    aside = target.with_name(target.name + UNDONE)
    try:
        os.replace(target, aside)
    except FileNotFoundError:
        raise CalibrationError(f"device {device!r} has no noise settings to undo") from None
    except OSError as exc:
        raise CalibrationError(f"{target.name}: cannot set it aside: {exc.strerror or exc}") from None
    return aside
