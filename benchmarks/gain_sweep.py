"""How the complementary filter's gain trades gyro drift against linear acceleration: 6D
inclination RMSE (deg) on BROAD (real recordings, the paper's metric over movement phases) and on
the simulator's scenarios (150 s each), for several gains. The default gain comes from this."""

from __future__ import annotations

import glob
from pathlib import Path

import numpy as np

from gateway import quaternion as Q
from gateway.filters import ComplementaryFilter, ComplementaryParams, run_over_arrays
from gateway.simulator import SCENARIOS, simulate

BROAD = Path(__file__).resolve().parents[2] / "shared" / "data" / "broad"
GAINS = (0.05, 0.1, 0.2, 0.5, 1.0)


def _inclination_rmse(est, truth, mask=None) -> float:
    err = np.array([Q.inclination_error_deg(tuple(e), tuple(t)) if not np.isnan(t[0]) else np.nan
                    for e, t in zip(est, truth)])
    if mask is not None:
        err = err[mask]
    return float(np.sqrt(np.nanmean(err ** 2)))


def run(gains=GAINS) -> list[dict]:
    import scipy.io
    trials = sorted(glob.glob(str(BROAD / "*.mat")))
    sims = {s: simulate(s, duration_s=150.0, rate_hz=100.0, seed=3) for s in SCENARIOS}
    rows = []
    for gain in gains:
        row = {"gain_per_s": gain}
        per_trial = []
        for path in trials:
            d = scipy.io.loadmat(path, squeeze_me=True)
            t = np.arange(len(d["imu_acc"])) / float(d["sampling_rate"])
            est = run_over_arrays(ComplementaryFilter(ComplementaryParams(gain_per_s=gain)), t, d["imu_gyr"], d["imu_acc"])
            per_trial.append(_inclination_rmse(est, d["opt_quat"], d["movement"].astype(bool)))
        row["broad_6d_mean"] = float(np.mean(per_trial)) if per_trial else float("nan")
        for name, c in sims.items():
            est = run_over_arrays(ComplementaryFilter(ComplementaryParams(gain_per_s=gain)), c.t_s, c.gyro_radps, c.accel_mps2)
            row[f"sim_{name}"] = _inclination_rmse(est, c.quat_true)
        rows.append(row)
    return rows
