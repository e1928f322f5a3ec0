"""`sim[:SCENARIO][@RATE_HZ]`: the built-in simulator, paced in real time."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator

from ..simulator import Simulator
from .base import Source, SourceEvent, SourceStatus


class SimulatorSource(Source):
    kind = "sim"

    def __init__(self, scenario: str = "motion", rate_hz: float = 100.0, seed: int = 1, spec: str = "") -> None:
        self.simulator = Simulator(scenario=scenario, rate_hz=rate_hz, seed=seed)
        self.rate_hz = rate_hz
        self.spec = spec or f"sim:{scenario}@{rate_hz:g}"
        self.description = f"simulator, scenario {scenario}, {rate_hz:g} Hz"

    async def events(self) -> AsyncIterator[SourceEvent]:
        loop = asyncio.get_running_loop()
        yield SourceStatus("connected", self.description)
        start = loop.time()
        for sample in self.simulator.samples():
            delay = start + sample.t_s - loop.time()
            if delay > 0:  # ahead of the clock: wait; behind it: catch up without sleeping
                await asyncio.sleep(delay)
            yield sample
