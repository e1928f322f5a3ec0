"""What every source provides: an async stream of samples and state changes."""

from __future__ import annotations

import abc
import asyncio
from collections.abc import AsyncIterator
from pathlib import Path
from dataclasses import dataclass
from typing import Literal

from ..sample import ImuSample

SourceState = Literal["connected", "lost", "reconnected", "ended", "error"]  # error: failed, restarting


@dataclass(frozen=True)
class SourceStatus:
    state: SourceState
    detail: str = ""


SourceEvent = ImuSample | SourceStatus


class SourceError(Exception):
    """A source that cannot start (missing file, unknown port); the message says what to do."""


class Source(abc.ABC):
    kind: str = ""  # sim, serial, replay
    spec: str = ""  # the --source text that made it
    description: str = ""  # for people: what it is
    rate_hz: float | None = None  # nominal sample rate, if known
    sends_fused_quaternions: bool | None = False  # True: samples carry `quat` (no filter); None: not known yet

    @abc.abstractmethod
    def events(self) -> AsyncIterator[SourceEvent]:
        """Samples as they come, with a SourceStatus whenever the state changes.

        The first event is SourceStatus("connected") once the source delivers.
        """

    def stats(self) -> dict:
        """Link counters (frames ok, CRC errors, sequence gaps...) for /healthz and viewers."""
        return {}

    def close(self) -> None:
        """Releases what the source started (a child process, a port). Called once at shutdown."""

    def describe(self) -> dict:
        return {"kind": self.kind, "spec": self.spec, "description": self.description}


class Pacer:
    """Lets samples out at their sensor time divided by `speed`, from the first one on; a source that
    fell behind catches up without sleeping."""

    def __init__(self, speed: float = 1.0) -> None:
        self.speed = speed
        self._start: tuple[float, float] | None = None  # (sensor time, loop time) of the first sample

    async def wait(self, t_s: float) -> None:
        loop = asyncio.get_running_loop()
        if self._start is None:
            self._start = (t_s, loop.time())
        t0, wall0 = self._start
        delay = wall0 + (t_s - t0) / self.speed - loop.time()
        if delay > 0:
            await asyncio.sleep(delay)


def checked_file_and_speed(kind: str, path: str, speed: float) -> Path:
    """The path of a file to play back, after checking it exists and the speed is positive."""
    file = Path(path)
    if not file.is_file():
        raise SourceError(f"{kind}: no such file: {file}")
    if not speed > 0:
        raise SourceError(f"{kind}: speed must be > 0, got {speed:g}")
    return file
