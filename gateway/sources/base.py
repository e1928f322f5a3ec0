"""What every source provides: an async stream of samples and state changes."""

from __future__ import annotations

import abc
from collections.abc import AsyncIterator
from dataclasses import dataclass
from typing import Literal

from ..sample import ImuSample

SourceState = Literal["connected", "lost", "reconnected", "ended"]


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
