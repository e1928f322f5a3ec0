"""`sim[:SCENARIO][@RATE_HZ]`: the built-in simulator, paced in real time. The `calibrate`
scenario's magnetometer is uncalibrated (seeded hard and soft iron, `Simulator(mag_calibrated=False)`):
what a calibration has to find."""

from __future__ import annotations

from collections.abc import AsyncIterator

from .simulator import Simulator
from .base import Pacer, Source, SourceError, SourceEvent, SourceStatus, positive_number, split_at

MAX_RATE_HZ = 2000.0
UNCALIBRATED_MAG_SCENARIOS = ("calibrate",)  # their magnetometer has hard and soft iron to find


def simulator_for(scenario: str, rate_hz: float, seed: int = 1) -> Simulator:
    """The simulator a source runs: the `calibrate` scenario with an uncalibrated magnetometer (so a
    calibration from the dashboard has iron to recover), the others with a calibrated one."""
    return Simulator(scenario=scenario, rate_hz=rate_hz, seed=seed,
                     mag_calibrated=scenario not in UNCALIBRATED_MAG_SCENARIOS)


class SimulatorSource(Source):
    kind = "sim"

    def __init__(self, scenario: str = "motion", rate_hz: float = 100.0, seed: int = 1, spec: str = "") -> None:
        self.simulator = simulator_for(scenario, rate_hz, seed)
        self.simulated_scenario = scenario
        self.rate_hz = rate_hz
        self.spec = spec or f"sim:{scenario}@{rate_hz:g}"
        self.description = f"simulator, scenario {scenario}, {rate_hz:g} Hz"

    def device_name(self) -> str:
        """`sim-SCENARIO`: each scenario is a device of its own (the `calibrate` one has iron in its
        magnetometer, the others none), so a calibration made on one is never applied to another."""
        return f"{self.kind}-{self.simulator.scenario}"

    def mag_reference(self) -> tuple[float, float] | None:
        """The simulated Earth field (norm, inclination) for the scenarios whose magnetometer is
        calibrated; the `calibrate` scenario's has iron to find, so its readings do not match it."""
        sim = self.simulator
        if not sim.mag_calibrated:
            return None
        return (sim.sensors.mag_field_uT, sim.sensors.mag_inclination_deg)

    @classmethod
    def from_spec(cls, rest: str, spec: str) -> SimulatorSource:
        """`sim[:SCENARIO][@RATE_HZ]`: scenario `motion`, 100 Hz by default."""
        from .simulator import SCENARIOS
        scenario, rate = split_at(rest)
        scenario = scenario or "motion"
        if scenario not in SCENARIOS:
            raise SourceError(f"--source {spec!r}: unknown scenario {scenario!r}; "
                              f"choose one of: {', '.join(SCENARIOS)}")
        rate_hz = positive_number(rate, "RATE_HZ", spec) if rate is not None else 100.0
        if rate_hz > MAX_RATE_HZ:
            raise SourceError(f"--source {spec!r}: RATE_HZ above {MAX_RATE_HZ:g} is not supported")
        return cls(scenario, rate_hz, spec=spec)

    async def events(self) -> AsyncIterator[SourceEvent]:
        yield SourceStatus("connected", self.description)
        pacer = Pacer()
        for sample in self.simulator.samples():
            await pacer.wait(sample.t_s)
            yield sample
