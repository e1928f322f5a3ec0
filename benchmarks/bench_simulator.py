"""Simulator speed: vectorized chunks (simulate / chunks) and per-sample records (samples).

    .venv/bin/python benchmarks/bench_simulator.py [--seconds 3600] [--rate 400]
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gateway.sources.simulator import SCENARIOS, Simulator  # noqa: E402


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def run(seconds: float = 3600.0, rate_hz: float = 400.0, sample_seconds: float = 600.0) -> dict[str, float]:
    """Measure; returns wall-clock seconds and rates by name (for an aggregating bench runner)."""
    out: dict[str, float] = {}
    for scenario in SCENARIOS:
        sim = Simulator(scenario, rate_hz=rate_hz, seed=1)
        n, dt_stream = _timed(lambda: sum(len(c) for c in sim.chunks(seconds)))
        _, dt_whole = _timed(lambda: sim.simulate(seconds))
        out[f"{scenario}_chunks_s"] = dt_stream
        out[f"{scenario}_chunks_samples_per_s"] = n / dt_stream
        out[f"{scenario}_simulate_s"] = dt_whole
    sim = Simulator("bumps", rate_hz=rate_hz, seed=1)
    n = int(round(sample_seconds * rate_hz))
    _, dt = _timed(lambda: sum(1 for _ in itertools.islice(sim.samples(), n)))
    out["samples_per_s"] = n / dt
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=3600.0, help="simulated duration per scenario")
    ap.add_argument("--rate", type=float, default=400.0, help="sample rate, Hz")
    ap.add_argument("--sample-seconds", type=float, default=600.0, help="duration for the per-sample run")
    args = ap.parse_args()
    r = run(args.seconds, args.rate, args.sample_seconds)
    print(f"simulator: {args.seconds:g} s at {args.rate:g} Hz per scenario")
    for scenario in SCENARIOS:
        print(
            f"  {scenario:6s} chunks(): {r[f'{scenario}_chunks_s']:.2f} s "
            f"({r[f'{scenario}_chunks_samples_per_s'] / 1e6:.2f} M samples/s, "
            f"{args.seconds / r[f'{scenario}_chunks_s']:.0f}x real time); "
            f"simulate() incl. concatenation: {r[f'{scenario}_simulate_s']:.2f} s"
        )
    print(f"  samples() (ImuSample records, bumps): {r['samples_per_s'] / 1e3:.0f} k samples/s")


if __name__ == "__main__":
    main()
