"""Gateway throughput: samples/s through the filter, the pipeline (tare, Euler, message) and JSON
serialization, each stage measured on its own and together, on the same simulated samples."""

from __future__ import annotations

import json
import time

from gateway.filters import make_filter
from gateway.pipeline import Pipeline
from gateway.sources.simulator import Simulator


def _rate(n: int, seconds: float) -> float:
    return n / seconds if seconds > 0 else float("inf")


def run(seconds_of_data: float = 60.0, rate_hz: float = 400.0) -> dict[str, float]:
    samples = list(Simulator("bumps", rate_hz, seed=1).samples(seconds_of_data))
    n = len(samples)
    out: dict[str, float] = {"samples": n}
    for name in ("complementary", "gyro"):
        f = make_filter(name)
        t0 = time.perf_counter()
        for s in samples:
            f.update(s.t_s, s.gyro_radps, s.accel_mps2, s.mag_uT)
        out[f"filter {name} samples/s"] = _rate(n, time.perf_counter() - t0)
    pipeline = Pipeline(make_filter("complementary"))
    t0 = time.perf_counter()
    messages = [pipeline.process(s, 1.7e9) for s in samples]
    out["filter+pipeline samples/s"] = _rate(n, time.perf_counter() - t0)
    dumps = json.JSONEncoder(separators=(",", ":")).encode
    t0 = time.perf_counter()
    for m in messages:
        dumps(m)
    out["json per-sample messages/s"] = _rate(n, time.perf_counter() - t0)
    t0 = time.perf_counter()
    for i in range(0, n, 4):
        dumps({"type": "samples", "samples": messages[i:i + 4]})
    out["json in batches of 4: samples/s"] = _rate(n, time.perf_counter() - t0)
    pipeline = Pipeline(make_filter("complementary"))
    t0 = time.perf_counter()
    for s in samples:
        dumps(pipeline.process(s, 1.7e9))
    out["end to end (filter+pipeline+json) samples/s"] = _rate(n, time.perf_counter() - t0)
    out["bytes per sample message"] = sum(len(dumps(m)) for m in messages[:1000]) / 1000
    return out


if __name__ == "__main__":
    for k, v in run().items():
        print(f"{k:45s} {v:12,.0f}")
