"""The noise report's accuracy and speed (gateway/analysis/noise_report.py) on the simulator's `still`
scenario, whose white noise, bias instability and random walk are known (SensorModel.still).

    python -m benchmarks noise            (1 h at 400 Hz, seed 1)

Prints, per sensor, the recovered figures against the injected ones (the board's: mean of the axes,
and the worst axis), and the time of the report on the hour, beside the anchor measured in the same
run: the textbook numpy Allan deviation (sample-major arrays, temporaries at every tau) that the
report's own loop replaces.
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gateway.analysis.allan import averaging_factors  # noqa: E402
from gateway.analysis.noise_report import noise_report  # noqa: E402
from gateway.sources.simulator import SensorModel, Simulator  # noqa: E402


def injected(rate_hz: float, s: SensorModel | None = None) -> dict[str, dict[str, float]]:
    """The still scenario's truth: N (the Allan deviation's -1/2 line at 1 s: rms / sqrt(rate)), B, K."""
    s = s or SensorModel.still()
    return {
        "gyro": {"white": s.gyro_noise_rms_radps(rate_hz) / math.sqrt(rate_hz),
                 "bias_instability": s.gyro_bias_instability_radps, "random_walk": s.gyro_rate_random_walk_radps_rts},
        "accel": {"white": s.accel_noise_mps2 / math.sqrt(rate_hz),
                  "bias_instability": s.accel_bias_instability_mps2, "random_walk": s.accel_random_walk_mps2_rts},
    }


def errors(report: dict, truth: dict) -> dict[str, dict[str, tuple[float, float]]]:
    """{sensor: {figure: (error of the board's figure, worst axis' error)}} relative."""
    out = {}
    for sensor, figures in truth.items():
        axes = report["sensors"][sensor]["axes"].values()
        out[sensor] = {}
        for figure, value in figures.items():
            board = report["sensors"][sensor]["summary"][figure] / value - 1.0
            worst = max((a[figure] / value - 1.0 for a in axes), key=abs)
            out[sensor][figure] = (board, worst)
    return out


def _textbook_adev(x: np.ndarray, rate_hz: float) -> np.ndarray:
    theta = np.vstack([np.zeros((1, x.shape[1])), np.cumsum((x - x.mean(axis=0)) / rate_hz, axis=0)])
    out = []
    for m in averaging_factors(len(x)):
        d = theta[2 * m:] - 2.0 * theta[m:-m] + theta[:-2 * m]
        tau = m / rate_hz
        out.append(np.sqrt((d * d).sum(axis=0) / (2.0 * tau * tau * len(d))))
    return np.array(out)


def run(seconds: float = 3600.0, rate_hz: float = 400.0, seed: int = 1) -> dict[str, object]:
    import scipy.optimize  # noqa: F401 - imported before the clock starts (as the CLI has it by then)
    import scipy.signal  # noqa: F401
    load_before = os.getloadavg()[0]
    t0 = time.perf_counter()
    c = Simulator("still", rate_hz=rate_hz, seed=seed).simulate(seconds)
    sim_s = time.perf_counter() - t0
    arrays = {"gyro": c.gyro_radps, "accel": c.accel_mps2, "mag": c.mag_uT}
    t0 = time.perf_counter()
    report = noise_report(c.t_s, arrays, source="sim:still")
    report_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for x in arrays.values():
        _textbook_adev(x, rate_hz)
    anchor_s = time.perf_counter() - t0
    out: dict[str, object] = {}
    for sensor, figures in errors(report, injected(rate_hz)).items():
        for figure, (board, worst) in figures.items():
            out[f"{sensor} {figure}: board error %"] = round(100 * board, 1)
            out[f"{sensor} {figure}: worst axis error %"] = round(100 * worst, 1)
    out["targets"] = "white (ARW, VRW) within 10 %, bias instability within 25 %"
    out["simulating the hour, s"] = round(sim_s, 2)
    out[f"report on {seconds / 3600:g} h at {rate_hz:g} Hz, s (target < 10)"] = round(report_s, 2)
    out["anchor: textbook numpy Allan deviation alone, 3 sensors, s"] = round(anchor_s, 2)
    out["report / anchor"] = round(report_s / anchor_s, 2)
    out["load average before, after"] = f"{load_before:.2f}, {os.getloadavg()[0]:.2f}"
    return out


if __name__ == "__main__":
    for k, v in run().items():
        print(f"  {k:58s} {v}")
