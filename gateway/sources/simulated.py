"""`sim[:SCENARIO][@RATE_HZ]`: the built-in simulator, paced in real time."""

from __future__ import annotations

from collections.abc import AsyncIterator

from ..simulator import Simulator
from .base import Pacer, Source, SourceEvent, SourceStatus


class SimulatorSource(Source):
    kind = "sim"

    def __init__(self, scenario: str = "motion", rate_hz: float = 100.0, seed: int = 1, spec: str = "") -> None:
        self.simulator = Simulator(scenario=scenario, rate_hz=rate_hz, seed=seed)
        self.rate_hz = rate_hz
        self.spec = spec or f"sim:{scenario}@{rate_hz:g}"
        self.description = f"simulator, scenario {scenario}, {rate_hz:g} Hz"

    async def events(self) -> AsyncIterator[SourceEvent]:
        yield SourceStatus("connected", self.description)
        pacer = Pacer()
        for sample in self.simulator.samples():
            await pacer.wait(sample.t_s)
            yield sample
