"""The device's noise settings on a running stream (gateway/calibration/noise_settings.py): the
`noise_settings` control with its one action, `undo` (the operator's, from the dashboard): the file is
set aside (`.noise.json.undone`, recoverable), the filters go back to their defaults, and `config`
says so. What the settings are is the stream's (`stream.noise_settings`, shown in `config` and
/healthz); this feature only changes it.
"""

from __future__ import annotations

import os
from typing import Any

from ..serve import wire
from ..stream_feature import StreamFeature
from . import noise_settings
from .errors import CalibrationError


class NoiseSettingsControl(StreamFeature):
    name = "noise_settings"

    def __init__(self, stream, directory: str | os.PathLike | None = None) -> None:
        self.stream = stream
        self.directory = directory  # None: the per-user calibration folder, where `noise --apply` writes

    def controls(self):
        return {"noise_settings": self._control}

    def _control(self, request: dict[str, Any]) -> dict[str, Any]:
        if request.get("action") != "undo":
            return wire.error("bad-value", '"action" must be "undo"')
        settings = self.stream.noise_settings
        if settings is None:
            return wire.error("calibration", "no noise settings are applied: nothing to undo")
        try:
            aside = noise_settings.set_aside(settings["device"], self.directory)
        except CalibrationError as exc:
            return wire.error("calibration", str(exc))
        self.stream.noise_settings = None
        pipeline = self.stream.pipeline
        pipeline.set_noise(None)
        self.stream.publish_config()
        return wire.ack("noise_settings", action="undo", device=settings["device"], kept_as=aside.name,
                        from_seq=pipeline.next_seq)


__all__ = ["NoiseSettingsControl"]
