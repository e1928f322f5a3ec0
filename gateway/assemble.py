"""The one place where a stream is put together: source -> pipeline (the chosen filter) -> hub,
with the features every served stream has (calibration, noise settings, replay control, markers,
device control, and the dashboard's recordings when a directory is given). The command line and the
tests' harness both build their streams here; outputs chosen per run (--record, --mqtt, --foxglove...) are added to
the stream it returns with `stream.add_feature(...)`.
"""

from __future__ import annotations

from pathlib import Path

from .calibration.live import CalibrationControl, LiveCalibration
from .calibration.noise_control import NoiseSettingsControl
from .calibration.noise_settings import applied as applied_noise
from .device.config import DeviceControl
from .filters import DEFAULT_FILTER, make_filter
from .outputs.marker_control import MarkerControl
from .pipeline import Pipeline
from .replay_control import ReplayControl
from .serve.hub import Hub
from .sources import Source
from .stream import Stream


def assemble_stream(source: Source, *, name: str = "main", filter_name: str = DEFAULT_FILTER,
                    hub: Hub | None = None, calibration: LiveCalibration | None = None,
                    recordings_dir: Path | None = None, recorder=None, noise_settings: dict | None = None) -> Stream:
    """A stream of `source` named `name`, its pipeline running `filter_name`. `calibration`: the
    device's live calibration (None: the stream runs uncalibrated, and `calibrate` says so);
    `recordings_dir`: where the dashboard's recordings go (None: no record/replay controls);
    `recorder`: a recorder already open (tests; the command line's --record opens its file once
    the port is bound); `noise_settings`: the device's `noise --apply` file as loaded (checked): the
    filters are built with the parameters it sets, and the dashboard shows it and can undo it."""
    noise = applied_noise(noise_settings)
    stream = Stream(source, Pipeline(make_filter(filter_name, noise), noise=noise), hub=hub, name=name,
                    recorder=recorder, noise_settings=noise_settings)
    stream.add_feature(CalibrationControl(stream, calibration))
    stream.add_feature(NoiseSettingsControl(stream))
    stream.add_feature(ReplayControl(stream))  # for a replay now or swapped in later
    stream.add_feature(MarkerControl(stream))  # markers into a recording, and a replay's markers
    stream.add_feature(DeviceControl(stream))  # the board's rate and full scales (serial, firmware-sim)
    if recordings_dir is not None:
        from .outputs.recordings_control import RecordingsControl
        from .outputs.recordings_dir import RecordingsDir
        stream.add_feature(RecordingsControl(stream, RecordingsDir(Path(recordings_dir))))
    return stream


__all__ = ["assemble_stream"]
