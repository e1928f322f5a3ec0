"""`replay:FILE[@SPEED]`: plays a recording CSV back at its recorded pace times SPEED."""

from __future__ import annotations

from collections.abc import AsyncIterator
from pathlib import Path

from ..recording import RecordingError, read_recording
from .base import Pacer, Source, SourceError, SourceEvent, SourceStatus, checked_file_and_speed


class ReplaySource(Source):
    kind = "replay"

    def __init__(self, path: str, speed: float = 1.0, spec: str = "") -> None:
        self.path = checked_file_and_speed("replay", path, speed)
        self.speed = speed
        self.spec = spec or f"replay:{path}@{speed:g}"
        self.description = f"replay of {self.path.name} at {speed:g}x"
        self.rate_hz, self.sends_fused_quaternions = _inspect(self.path)

    async def events(self) -> AsyncIterator[SourceEvent]:
        yield SourceStatus("connected", self.description)
        pacer = Pacer(self.speed)
        try:
            for sample, _recorded_q in read_recording(self.path):
                await pacer.wait(sample.t_s)
                yield sample
        except RecordingError as exc:
            yield SourceStatus("ended", f"replay stopped: {exc}")
            return
        yield SourceStatus("ended", f"end of {self.path.name}")


def _inspect(path: Path) -> tuple[float | None, bool]:
    """From the first rows: the sample rate (None if the time stamps do not tell), and whether
    the rows carry fused quaternions only. A file that is no recording fails here, at start."""
    times, fused = [], False
    try:
        for sample, _ in read_recording(path):
            times.append(sample.t_s)
            fused = not sample.has_raw
            if len(times) >= 50:
                break
    except RecordingError as exc:
        raise SourceError(str(exc)) from None
    if not times:
        raise SourceError(f"replay: {path} holds no samples")
    if len(times) < 2 or times[-1] <= times[0]:
        return None, fused
    return (len(times) - 1) / (times[-1] - times[0]), fused
