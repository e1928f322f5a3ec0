"""How the complementary filter's gain trades gyro drift against linear acceleration: 6D
inclination RMSE (deg) on BROAD (real recordings, the paper's metric over movement phases) and on
the simulator's scenarios (150 s each), for several gains. The default gain comes from this."""

from __future__ import annotations

import numpy as np

from benchmarks.accuracy import quat_errors_deg, rmse
from benchmarks.broad_data import load_broad, trial_paths
from gateway.filters import ComplementaryFilter, ComplementaryParams, run_over_arrays
from gateway.sources.simulator import SCENARIOS, simulate

GAINS = (0.05, 0.1, 0.2, 0.5, 1.0)


def _inclination_rmse(est, truth, mask=None) -> float:
    return rmse(quat_errors_deg(est, truth), mask)[2]


def run(gains=GAINS) -> list[dict]:
    trials = trial_paths()
    sims = {s: simulate(s, duration_s=150.0, rate_hz=100.0, seed=3) for s in SCENARIOS}
    rows = []
    for gain in gains:
        row = {"gain_per_s": gain}
        per_trial = []
        for path in trials:
            d = load_broad(path)
            est = run_over_arrays(ComplementaryFilter(ComplementaryParams(gain_per_s=gain)), d["t"], d["gyr"], d["acc"])
            per_trial.append(_inclination_rmse(est, d["truth"], d["mask"]))
        row["broad_6d_mean"] = float(np.mean(per_trial)) if per_trial else float("nan")
        for name, c in sims.items():
            est = run_over_arrays(ComplementaryFilter(ComplementaryParams(gain_per_s=gain)), c.t_s, c.gyro_radps, c.accel_mps2)
            row[f"sim_{name}"] = _inclination_rmse(est, c.quat_true)
        rows.append(row)
    return rows
