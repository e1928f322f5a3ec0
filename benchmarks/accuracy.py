"""Orientation accuracy of every filter of the project, side by side with the reference libraries.

    python -m benchmarks.accuracy [--quick] [--no-ahrs] [--processes 2]

Data:
- BROAD (30 real recordings with optical ground truth; found by benchmarks/broad_data.py in
  $IMUSCOPE_BROAD_DIR or ../shared/data/broad). The paper's metric:
  per trial, the RMSE over the `movement` samples of the world-frame error q_est * conj(q_true)
  (total / heading / inclination, deg); a filter is judged by the mean over the trials, with ONE
  parameter set for all of them. The project's filters run as `gateway filter` runs them: the filter
  class, `update` per sample on the recording's arrays (t = index / sampling_rate).
  9D uses the magnetometer, 6D does not (heading is then meaningless: only inclination counts).
- The simulator (`gateway/sources/simulator.py`, seed 3, 100 Hz, 150 s): rest; motion with returns to rest;
  linear-acceleration bumps; motion with an uncalibrated magnetometer (hard/soft iron). RMSE over
  all samples after the first 5 s (start-up convergence excluded). The magnetometer is passed
  sample-and-hold, as the simulator source does.

Reference implementations (library APIs, their own conventions converted here):
`lib:vqf` (vqf defaults, batch), `lib:vqf-offline` (non-causal), `lib:fusion` (imufusion defaults
but ENU and gain 0.5), `lib:madgwick` (ahrs, beta 0.12 = the BROAD paper's TAGP value),
`lib:mahony` (ahrs, Kp 0.74, Ki 0.0012 = the paper's). ahrs runs at ~17k samples/s: the whole
table takes a few minutes on two cores (`--no-ahrs` skips it, `--quick` uses 6 trials).
"""

from __future__ import annotations

import argparse
import functools
import math
import multiprocessing
import sys
import time

import numpy as np

from benchmarks.broad_data import BroadDataMissing, load_broad, trial_paths
from gateway import quaternion_np as QN
from gateway.filters import FILTERS, make_filter, run_over_arrays
from gateway.units import STANDARD_GRAVITY_M_S2

QUICK_TRIALS = ("01_", "06_", "10_", "14_", "24_", "31_")
SIM_SCENARIOS = (("rest", True), ("motion", True), ("bumps", True), ("motion", False))
SIM_SEED, SIM_RATE_HZ, SIM_DURATION_S, SIM_SKIP_S = 3, 100.0, 150.0, 5.0
PROJECT = tuple(FILTERS)  # complementary, gyro, vqf, fusion
REFERENCES = ("lib:vqf", "lib:vqf-offline", "lib:fusion", "lib:madgwick", "lib:mahony")


# --------------------------------------------------------------------------- the metric

quat_errors_deg = QN.broad_errors_deg
"""(N, 3): total, heading, inclination error (deg) of est against truth: BROAD's metric (one definition,
gateway/quaternion_np.py); NaN where the truth is NaN."""


def rmse(err: np.ndarray, mask=None) -> tuple[float, float, float]:
    if mask is not None:
        err = err[mask]
    with np.errstate(invalid="ignore"):
        r = np.sqrt(np.nanmean(err ** 2, axis=0))
    return tuple(float(x) for x in r)


# --------------------------------------------------------------------------- data

def broad_trials(quick: bool = False) -> list[str]:
    return [str(p) for p in trial_paths(QUICK_TRIALS if quick else None)]


@functools.lru_cache(maxsize=8)
def load_sim(scenario: str, calibrated: bool) -> dict:
    from gateway.sources.simulator import simulate
    c = simulate(scenario, duration_s=SIM_DURATION_S, rate_hz=SIM_RATE_HZ, seed=SIM_SEED, mag_calibrated=calibrated)
    return {"t": c.t_s, "rate": SIM_RATE_HZ, "gyr": np.ascontiguousarray(c.gyro_radps),
            "acc": np.ascontiguousarray(c.accel_mps2), "mag": np.ascontiguousarray(c.mag_uT),
            "truth": c.quat_true, "mask": c.t_s >= SIM_SKIP_S}


# --------------------------------------------------------------------------- running a filter

def _nwu_to_enu(q: np.ndarray) -> np.ndarray:
    """sensor -> NWU estimates as sensor -> ENU: turned +90 deg about Up."""
    return QN.multiply(QN.yaw_rotation(math.pi / 2), q)


def run_filter(name: str, d: dict, use_mag: bool, params=None) -> np.ndarray:
    """(N, 4) estimates of filter `name` (a project filter or a 'lib:' reference) on data d."""
    mag = d["mag"] if use_mag else None
    if not name.startswith("lib:"):
        f = FILTERS[name](params) if params is not None else make_filter(name)
        return run_over_arrays(f, d["t"], d["gyr"], d["acc"], mag)
    ts = 1.0 / d["rate"]
    if name == "lib:vqf":
        import vqf
        r = vqf.VQF(ts).updateBatch(d["gyr"], d["acc"], mag) if use_mag else vqf.VQF(ts).updateBatch(d["gyr"], d["acc"])
        return r["quat9D"] if use_mag else r["quat6D"]
    if name == "lib:vqf-offline":
        import vqf
        r = vqf.offlineVQF(d["gyr"], d["acc"], mag, ts)
        return r["quat9D"] if use_mag else r["quat6D"]
    if name == "lib:fusion":
        import imufusion
        ahrs = imufusion.Ahrs()
        s = imufusion.AhrsSettings()
        s.convention, s.gain, s.sample_rate = imufusion.CONVENTION_ENU, 0.5, d["rate"]
        s.acceleration_rejection, s.magnetic_rejection, s.rejection_timeout = 10.0, 10.0, 5.0
        ahrs.set_settings(s)
        ahrs.set_sample_period(ts)
        bias = imufusion.Bias()
        bs = imufusion.BiasSettings()
        bs.sample_rate = d["rate"]
        bias.set_settings(bs)
        gyr, acc = np.degrees(d["gyr"]), d["acc"] / STANDARD_GRAVITY_M_S2  # Fusion: deg/s and g
        out = np.empty((len(gyr), 4))
        for i in range(len(gyr)):
            g = bias.update(gyr[i])
            if use_mag:
                ahrs.update(g, acc[i], mag[i])
            else:
                ahrs.update_no_magnetometer(g, acc[i])
            out[i] = ahrs.get_quaternion()
        return out
    if name in ("lib:madgwick", "lib:mahony"):
        from ahrs.filters import Madgwick, Mahony
        f = (Madgwick(frequency=d["rate"], gain=0.12) if name == "lib:madgwick"
             else Mahony(frequency=d["rate"], k_P=0.74, k_I=0.0012))
        q = np.array([1.0, 0.0, 0.0, 0.0])
        out = np.empty((len(d["t"]), 4))
        gyr, acc = d["gyr"], d["acc"]
        if use_mag:
            m_nT = mag * 1000.0  # ahrs documents nT (only the direction matters)
            for i in range(len(out)):
                q = f.updateMARG(q, gyr[i], acc[i], m_nT[i])
                out[i] = q
        else:
            for i in range(len(out)):
                q = f.updateIMU(q, gyr[i], acc[i])
                out[i] = q
        return _nwu_to_enu(out)  # ahrs' Madgwick/Mahony estimate sensor -> NWU
    raise ValueError(f"unknown filter {name!r}")


def _task(args) -> tuple:
    name, source, use_mag, params = args
    d = load_sim(*source[1:]) if source[0] == "sim" else load_broad(source[1])
    t0 = time.perf_counter()
    est = run_filter(name, d, use_mag, params)
    seconds = time.perf_counter() - t0
    return (name, source, use_mag, rmse(quat_errors_deg(est, d["truth"]), d["mask"]), len(d["t"]), seconds)


def evaluate(names, trials, use_mags=(True, False), sims=SIM_SCENARIOS, params=None, processes=2) -> list[tuple]:
    tasks = [(n, ("broad", p), m, params) for n in names for p in trials for m in use_mags]
    tasks += [(n, ("sim", s, cal), m, params) for n in names for s, cal in sims for m in use_mags]
    tasks.sort(key=lambda t: t[0].startswith("lib:ma"), reverse=True)  # the slow ones first
    if processes > 1:
        with multiprocessing.get_context("fork").Pool(processes) as pool:
            return pool.map(_task, tasks, chunksize=1)
    return [_task(t) for t in tasks]


def summarize(results) -> list[dict]:
    """One row per filter and mode: BROAD mean RMSE and the sim scenarios' RMSE, deg; samples/s."""
    rows = {}
    for name, source, use_mag, r, n, seconds in results:
        row = rows.setdefault((name, use_mag), {"filter": name, "mode": "9D" if use_mag else "6D",
                                                "broad": [], "samples": 0, "seconds": 0.0})
        if source[0] == "broad":
            row["broad"].append(r)
            row["samples"] += n
            row["seconds"] += seconds
        else:
            row[f"sim_{source[1]}{'' if source[2] else '_uncal'}"] = r
    out = []
    for row in rows.values():
        b = np.array(row.pop("broad")) if row["broad"] else np.full((1, 3), np.nan)
        row["broad_mean"] = tuple(float(x) for x in b.mean(axis=0))
        row["broad_trials"] = len(b)
        row["samples_per_s"] = row["samples"] / row["seconds"] if row["seconds"] else float("nan")
        out.append(row)
    return out


def run(quick: bool = False, ahrs: bool = True, processes: int = 2, names=None) -> list[dict]:
    names = list(names) if names is not None else list(PROJECT) + [r for r in REFERENCES if ahrs or "ma" not in r[4:6]]
    return summarize(evaluate(names, broad_trials(quick), processes=processes))


def format_table(rows: list[dict]) -> str:
    sims = [f"sim_{s}{'' if c else '_uncal'}" for s, c in SIM_SCENARIOS]
    head = ["filter", "mode", "BROAD tot/head/incl"] + [s[4:] for s in sims] + ["BROAD samples/s"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    fmt = lambda r: "/".join("-" if not math.isfinite(x) else f"{x:.2f}" for x in r)  # noqa: E731
    for row in sorted(rows, key=lambda r: (r["mode"] != "9D", r["filter"].startswith("lib:"), r["filter"])):
        r6 = row["mode"] == "6D"
        cell = lambda r: f"{r[2]:.2f}" if r6 else fmt(r)  # noqa: E731  6D: inclination only
        lines.append("| " + " | ".join([row["filter"], row["mode"], cell(row["broad_mean"])]
                                       + [cell(row.get(s, (math.nan,) * 3)) for s in sims]
                                       + [f"{row['samples_per_s']:,.0f}"]) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.accuracy", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="6 BROAD trials instead of 30")
    ap.add_argument("--no-ahrs", action="store_true", help="skip ahrs' Madgwick / Mahony (slow, pure Python)")
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--filters", nargs="*", help="only these (project names or lib:...)")
    args = ap.parse_args(argv)
    t0 = time.time()
    try:
        rows = run(args.quick, not args.no_ahrs, args.processes, args.filters)
    except BroadDataMissing as exc:
        print(f"python -m benchmarks.accuracy: {exc}", file=sys.stderr)
        return 1
    print(f"RMSE, deg: BROAD = mean over {rows[0]['broad_trials']} trials (9D: total/heading/inclination; "
          f"6D: inclination); sim = 150 s at 100 Hz, after 5 s; uncal = uncalibrated magnetometer")
    print(format_table(rows))
    print(f"({time.time() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
