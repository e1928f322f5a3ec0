"""What every source provides: an async stream of samples and state changes."""

from __future__ import annotations

import abc
import asyncio
from collections.abc import AsyncIterator
from pathlib import Path
from dataclasses import dataclass
from typing import Literal

from ..errors import UsageError
from ..sample import ImuSample

SourceState = Literal["connected", "lost", "reconnected", "ended", "error"]  # error: failed, restarting


@dataclass(frozen=True)
class SourceStatus:
    state: SourceState
    detail: str = ""


@dataclass(frozen=True)
class SourceFormat:
    """The source's format became known, or changed (a serial stream tells it by its first bytes):
    `fused` True when its samples carry fused quaternions (no filter runs), False for raw sensors.
    Emitted by the source itself, before the first sample of that format; the stream passes it to the
    pipeline (`Pipeline.source_sends_fused`, the one flag config, stats and recordings read)."""
    fused: bool | None


SourceEvent = ImuSample | SourceStatus | SourceFormat


class SourceError(UsageError):
    """A source that cannot start (missing file, unknown port); the message says what to do."""


def split_at(text: str) -> tuple[str, str | None]:
    """`HEAD@TAIL` -> (HEAD, TAIL); no @: (text, None)."""
    head, sep, tail = text.rpartition("@")
    return (head, tail) if sep else (text, None)


def positive_number(text: str, what: str, spec: str, kind=float):
    """A number > 0 from a spec, or a SourceError naming `what`."""
    try:
        value = kind(text)
    except ValueError:
        raise SourceError(f"--source {spec!r}: {what} must be a number, got {text!r}") from None
    if not value > 0:
        raise SourceError(f"--source {spec!r}: {what} must be > 0, got {text!r}")
    return value


def file_and_speed(rest: str, spec: str, example: str) -> tuple[str, float]:
    """FILE[@SPEED] of a playback spec (speed 1 by default)."""
    path, speed = split_at(rest)
    if not path:
        raise SourceError(f"--source {spec!r}: give a file, e.g. {example}")
    return path, positive_number(speed, "SPEED", spec) if speed is not None else 1.0


class Source(abc.ABC):
    kind: str = ""  # sim, serial, replay
    spec: str = ""  # the --source text that made it
    description: str = ""  # for people: what it is
    rate_hz: float | None = None  # nominal sample rate, if known
    sends_fused_quaternions: bool | None = False  # True: samples carry `quat` (no filter); None: not known yet
    # what a source can do, declared here with the defaults of a source that cannot (no probing):
    byte_stream: bool = False  # reads bytes through a decoder (serial, firmware-sim): --record-raw works
    device_link = None  # gateway/device/link.py DeviceLink of a board whose rate and full scales can be set
    simulated_scenario: str | None = None  # the simulator scenario whose data it gives (None: real data)

    @classmethod
    def from_spec(cls, rest: str, spec: str) -> Source:
        """The source for `--source KIND:REST` (`spec`: the whole text, for messages); raises
        SourceError with one line for a malformed one. Each kind parses its own."""
        raise SourceError(f"--source {spec!r}: this kind of source is not made from a spec")

    def device_name(self) -> str:
        """The calibration device this source implies when none is named (`--device`)."""
        return self.kind

    def board_identity(self) -> str | None:
        """What identifies the board behind the source now (a USB identity), None: nothing does."""
        return None

    def board_name(self) -> str | None:
        """A name a person recognises for the board behind the source (`Arduino Uno`, from the OS's USB
        listing), bounded and printable; None: no board, or none named."""
        return None

    def former_device_names(self) -> list[str]:
        """Names this source's calibration may have been saved under before (oldest rule last)."""
        return []

    @property
    def detected_format(self) -> str | None:
        """The format a decoder learnt from the bytes (protocol v1, sketch or thesis lines); None: none
        yet, or no decoder."""
        return None

    def set_euler_order(self, euler_order: str) -> None:
        """The order of the angles of a sketch's `Orientation:` lines (--euler-order), for a source that
        decodes them; the others have no such lines."""

    def device_info(self):
        """The board's last INFO (gateway/decoders/protocol_v1 InfoFrame), None without one."""
        return None

    def mag_reference(self) -> tuple[float, float] | None:
        """The local magnetic field this source knows without measuring it, (norm uT, dip deg positive
        down), for its already calibrated magnetometer: only a simulator knows its world. None: not known."""
        return None

    def recorded_orientation(self) -> dict | None:
        """A replay of a file that carries its own orientation (a foreign MCAP's Imu with it set):
        {"playing": True while that orientation plays (else a filter runs on the file's raw values),
        "refilter": None if the raw values can be filtered instead, else why not (one line)}.
        None for every other source."""
        return None

    def set_recorded_orientation(self, playing: bool) -> None:
        """Plays the file's own orientation (True) or its raw values through the filter (False);
        ValueError with one line if the source cannot."""
        raise ValueError("this source has no recorded orientation to play: a filter runs on it")

    @abc.abstractmethod
    def events(self) -> AsyncIterator[SourceEvent]:
        """Samples as they come, with a SourceStatus whenever the state changes.

        The first event is SourceStatus("connected") once the source delivers. A source whose format
        becomes known or changes while it runs (a byte stream learns it from its first bytes) emits a
        SourceFormat before the first sample of that format; the others' `sends_fused_quaternions`
        holds from the start.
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
