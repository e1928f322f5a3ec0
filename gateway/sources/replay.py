"""`replay:FILE[@SPEED]`: plays a recording CSV back at its recorded pace times SPEED.

A bad row (malformed, time not finite or going backwards, or a value `sample_problem` refuses, such
as a quaternion of zeros) is skipped and counted (`rejected` in `stats()`); it never ends the
replay. A file with no usable sample in its first rows is refused at start. A pause in the
recording longer than MAX_REPLAY_GAP_S plays as MAX_REPLAY_GAP_S (the samples keep their time), so
a jump from 0 to 1e300 s cannot stall the replay.
"""

from __future__ import annotations

from collections.abc import AsyncIterator, Iterator
from pathlib import Path

from ..recording import RecordingError, read_recording
from ..sample import ImuSample, sample_problem
from .base import Pacer, Source, SourceError, SourceEvent, SourceStatus, checked_file_and_speed

MAX_REPLAY_GAP_S = 5.0  # a longer pause in the recording plays as this long (recorded time)
INSPECT_SAMPLES = 50  # the rate is measured over this many first samples
INSPECT_ROWS = 1000  # a file whose first this many rows hold no usable sample is refused


class PauseCompressor:
    """Maps recorded times to playing times: steps as recorded, but none longer than MAX_REPLAY_GAP_S."""

    def __init__(self) -> None:
        self._last_t_s: float | None = None
        self._paced_s = 0.0

    def __call__(self, t_s: float) -> float:
        if self._last_t_s is not None:
            self._paced_s += min(max(t_s - self._last_t_s, 0.0), MAX_REPLAY_GAP_S)
        else:
            self._paced_s = t_s
        self._last_t_s = t_s
        return self._paced_s


class ReplaySource(Source):
    kind = "replay"

    def __init__(self, path: str, speed: float = 1.0, spec: str = "") -> None:
        self.path = checked_file_and_speed("replay", path, speed)
        self.speed = speed
        self.spec = spec or f"replay:{path}@{speed:g}"
        self.description = f"replay of {self.path.name} at {speed:g}x"
        self.rejected = 0
        self.last_rejected: str | None = None  # why, with the line (no path: viewers see it)
        self.rate_hz, self.sends_fused_quaternions = _inspect(self.path)

    def stats(self) -> dict:
        return {"format": "recording", "rejected": self.rejected, "last_rejected": self.last_rejected}

    async def events(self) -> AsyncIterator[SourceEvent]:
        yield SourceStatus("connected", self.description)
        pacer, paced = Pacer(self.speed), PauseCompressor()
        try:
            for sample in self._usable_samples():
                await pacer.wait(paced(sample.t_s))
                yield sample
        except RecordingError as exc:
            yield SourceStatus("ended", f"replay stopped: {self._without_path(str(exc))}")
            return
        yield SourceStatus("ended", f"end of {self.path.name}")

    def _usable_samples(self) -> Iterator[ImuSample]:
        for sample, _recorded_q in read_recording(self.path, on_bad_row=lambda exc: self._reject(str(exc))):
            problem = sample_problem(sample)
            if problem is None:
                yield sample
            else:
                self._reject(f"t={sample.t_s:g} s: {problem}")

    def _reject(self, reason: str) -> None:
        self.rejected += 1
        self.last_rejected = self._without_path(reason)[:200]

    def _without_path(self, text: str) -> str:
        return text.replace(f"{self.path}:", "line ").replace(str(self.path), self.path.name)


def _inspect(path: Path) -> tuple[float | None, bool]:
    """From the first usable rows: the sample rate (None if the time stamps do not tell), and whether
    the rows carry fused quaternions only. A file that is no recording fails here, at start."""
    times, fused, bad = [], False, []
    try:
        for sample, _ in read_recording(path, on_bad_row=bad.append):
            if sample_problem(sample) is not None:
                bad.append(sample)
            else:
                times.append(sample.t_s)
                fused = not sample.has_raw
            if len(times) >= INSPECT_SAMPLES or len(bad) >= INSPECT_ROWS:
                break
    except RecordingError as exc:
        raise SourceError(str(exc)) from None
    if not times:
        first = next((str(b) for b in bad if isinstance(b, RecordingError)), "")
        raise SourceError(f"replay: {path} holds no usable sample" + (f" (first problem: {first})" if first else ""))
    if len(times) < 2 or times[-1] <= times[0]:
        return None, fused
    return (len(times) - 1) / (times[-1] - times[0]), fused
