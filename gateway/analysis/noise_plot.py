"""The noise report drawn with matplotlib (an optional dependency: `imuscope[plots]`): per sensor,
the Allan deviation per axis on log-log axes with its confidence band and the fitted terms, and the
Welch PSD. PNG or SVG, for papers."""

from __future__ import annotations

from pathlib import Path

AXIS_COLOURS = {"x": "#d62728", "y": "#2ca02c", "z": "#1f77b4"}  # x red, y green, z blue (as the dashboard)


def draw(report: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sensors = report["sensors"]
    fig, grid = plt.subplots(len(sensors), 2, figsize=(11, 3.6 * len(sensors)), squeeze=False)
    for row, (name, sensor) in zip(grid, sensors.items()):
        unit = sensor["unit"]
        adev_ax, psd_ax = row
        for ax_name, a in sensor["axes"].items():
            c = AXIS_COLOURS[ax_name]
            al = a["allan"]
            adev_ax.loglog(al["tau_s"], al["adev"], color=c, label=ax_name)
            adev_ax.fill_between(al["tau_s"], al["lo"], al["hi"], color=c, alpha=0.15, linewidth=0)
            adev_ax.loglog(al["tau_s"], al["fit"], color=c, linestyle=":", linewidth=1)
            psd_ax.loglog(a["psd"]["f_hz"], a["psd"]["density"], color=c, label=ax_name)
        adev_ax.set(title=f"{name}: overlapping Allan deviation", xlabel="tau (s)", ylabel=unit)
        psd_ax.set(title=f"{name}: PSD (Welch, one-sided)", xlabel="frequency (Hz)", ylabel=f"{unit}/sqrt(Hz)")
        for ax in row:
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(loc="best", fontsize="small")
    fig.suptitle(f"imuscope noise report: {report['source']} ({report['duration_s'] / 60:.1f} min at "
                 f"{report['rate_hz']:g} Hz); dotted: fitted N, B, K")
    fig.tight_layout()
    fig.savefig(path, format=path.suffix.lower().lstrip("."))
    plt.close(fig)
