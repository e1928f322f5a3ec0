"""`raw:FILE[@SPEED]`: plays a raw serial capture (`--record-raw`) back through the same decoder.

Pacing follows the samples' device time (serial protocol, CSV text) times SPEED. Text lines without a
time are re-timed from their count: the thesis's `w x y z` lines at 50 a second (that firmware's
rate), the Adafruit/MotionCal sketches' lines at 100 a second (their examples' loop), times SPEED.
"""

from __future__ import annotations

import dataclasses
from collections.abc import AsyncIterator

from ..decoders.detect import SKETCH_LINES, THESIS_LINES, AutoDecoder
from .base import Pacer, Source, SourceError, SourceEvent, SourceStatus, checked_file_and_speed, file_and_speed

CHUNK_BYTES = 64
UNTIMED_LINES_HZ = {THESIS_LINES: 50.0, SKETCH_LINES: 100.0}  # formats whose lines carry no time


class RawReplaySource(Source):
    kind = "raw"

    def __init__(self, path: str, speed: float = 1.0, spec: str = "") -> None:
        self.path = checked_file_and_speed("raw", path, speed)
        self.speed = speed
        self.spec = spec or f"raw:{path}@{speed:g}"
        self.description = f"raw capture {self.path.name} at {speed:g}x"
        self.decoder = AutoDecoder(clock=lambda: 0.0)
        probe = AutoDecoder(clock=lambda: 0.0)
        with open(self.path, "rb") as f:
            probe.feed(f.read(8192))
        if probe.format is None:
            raise SourceError(f"raw: {self.path}: no protocol v1 frame, `w x y z` line, CSV sample or "
                              "Adafruit/MotionCal sketch line in its first 8 KiB: not a capture imuscope can read")
        self.sends_fused_quaternions = probe.sends_fused_quaternions

    @classmethod
    def from_spec(cls, rest: str, spec: str) -> RawReplaySource:
        """`raw:FILE[@SPEED]`."""
        return cls(*file_and_speed(rest, spec, "raw:capture.bin"), spec=spec)

    @property
    def detected_format(self) -> str | None:
        return self.decoder.format

    def set_euler_order(self, euler_order: str) -> None:
        self.decoder.set_euler_order(euler_order)

    def stats(self) -> dict:
        return {"format": self.decoder.format, **self.decoder.stats()}

    async def events(self) -> AsyncIterator[SourceEvent]:
        yield SourceStatus("connected", self.description)
        pacer = Pacer(self.speed)
        lines = 0
        with open(self.path, "rb") as f:
            while chunk := f.read(CHUNK_BYTES):
                for sample in self.decoder.feed(chunk):
                    rate_hz = UNTIMED_LINES_HZ.get(self.decoder.format)
                    if rate_hz is not None:
                        sample = dataclasses.replace(sample, t_s=lines / rate_hz)
                        lines += 1
                    await pacer.wait(sample.t_s)
                    yield sample
        yield SourceStatus("ended", f"end of {self.path.name}")
