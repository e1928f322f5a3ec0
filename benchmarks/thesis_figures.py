"""The thesis's figures 22-25, reproduced: quaternion w, x, y, z over time, gyro integration only
against the filtered estimate, (a) at rest for ~150 s and (b) moved, then put back and left at rest.

    python -m benchmarks.thesis_figures OUTDIR [--recording FILE.csv] [--filter NAME] [--rate 100]

Writes PNGs (matplotlib, Agg backend):
- fig22_rest_gyro_only.png, fig23_rest_filtered.png: the simulator's `rest` scenario, 150 s;
- fig24_motion_gyro_only.png, fig25_motion_filtered.png: the `motion` scenario (moves and returns), 150 s;
  the ground truth is drawn dashed;
- with --recording: recording_gyro_only.png, recording_filtered.png from a recording CSV (no truth).
The filtered figures use the 6D mode (no magnetometer), as the thesis did, unless --mag is given.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from gateway.filters import DEFAULT_FILTER, make_filter, run_over_arrays
from gateway.sources.simulator import simulate

COMPONENTS = ("w", "x", "y", "z")


def _plot(path: Path, t, q, title: str, truth=None) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(9, 4.5), dpi=110)
    colors = ("k", "tab:red", "tab:green", "tab:blue")
    for i, (name, color) in enumerate(zip(COMPONENTS, colors)):
        ax.plot(t, q[:, i], color=color, lw=1.1, label=name)
        if truth is not None:
            ax.plot(t, truth[:, i], color=color, lw=0.8, ls="--", alpha=0.6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("quaternion component")
    ax.set_ylim(-1.05, 1.05)
    ax.set_title(title + ("  (dashed: ground truth)" if truth is not None else ""))
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", ncol=4)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _same_sign(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """q and -q are one rotation: draw the estimate in the hemisphere of the reference."""
    flip = np.sum(q * ref, axis=1) < 0
    q = q.copy()
    q[flip] *= -1
    return q


def make_figures(outdir, recording=None, filter_name: str = DEFAULT_FILTER, rate_hz: float = 100.0,
                 use_mag: bool = False, duration_s: float = 150.0) -> list[Path]:
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for scenario, (n_gyro, n_filt), what in (("rest", (22, 23), "at rest"),
                                             ("motion", (24, 25), "moved, put back, at rest")):
        c = simulate(scenario, duration_s=duration_s, rate_hz=rate_hz, seed=3, mag_calibrated=True)
        mag = c.mag_uT if use_mag else None
        gyro = _same_sign(run_over_arrays(make_filter("gyro"), c.t_s, c.gyro_radps, c.accel_mps2), c.quat_true)
        filt = _same_sign(run_over_arrays(make_filter(filter_name), c.t_s, c.gyro_radps, c.accel_mps2, mag),
                          c.quat_true)
        written.append(_plot(out / f"fig{n_gyro}_{scenario}_gyro_only.png", c.t_s, gyro,
                             f"Fig. {n_gyro}: {what}, gyro integration only (simulator)", c.quat_true))
        written.append(_plot(out / f"fig{n_filt}_{scenario}_filtered.png", c.t_s, filt,
                             f"Fig. {n_filt}: {what}, {filter_name} filter {'9D' if use_mag else '6D'} (simulator)",
                             c.quat_true))
    if recording is not None:
        from gateway.outputs.csv_recording import read_recording
        rows = [s for s, _ in read_recording(Path(recording)) if s.has_raw]
        t = np.array([s.t_s for s in rows])
        gyr = np.array([s.gyro_radps for s in rows])
        acc = np.array([s.accel_mps2 for s in rows])
        mag = None
        if use_mag:
            mag = np.array([s.mag_uT if s.mag_uT is not None else (np.nan,) * 3 for s in rows])
        t = t - t[0]
        gyro = run_over_arrays(make_filter("gyro"), t, gyr, acc)
        filt = _same_sign(run_over_arrays(make_filter(filter_name), t, gyr, acc, mag), gyro)
        written.append(_plot(out / "recording_gyro_only.png", t, gyro, f"{Path(recording).name}: gyro integration only"))
        written.append(_plot(out / "recording_filtered.png", t, filt, f"{Path(recording).name}: {filter_name} filter"))
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.thesis_figures", description=__doc__.split("\n\n")[0])
    ap.add_argument("outdir")
    ap.add_argument("--recording", help="a recording CSV (v1) to plot as well")
    ap.add_argument("--filter", default=DEFAULT_FILTER)
    ap.add_argument("--rate", type=float, default=100.0, help="simulator rate, Hz")
    ap.add_argument("--mag", action="store_true", help="use the magnetometer (9D) in the filtered figures")
    args = ap.parse_args(argv)
    for p in make_figures(args.outdir, args.recording, args.filter, args.rate, args.mag):
        print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
