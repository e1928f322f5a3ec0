"""The noise report (gateway/analysis/noise_report.py) as Markdown, for people and papers."""

from __future__ import annotations

UNITS = {  # per sensor: (white, bias, walk) units
    "gyro": ("rad/s/sqrt(Hz)", "rad/s", "rad/s/sqrt(s)"),
    "accel": ("m/s^2/sqrt(Hz)", "m/s^2", "m/s^2/sqrt(s)"),
    "mag": ("uT/sqrt(Hz)", "uT", "uT/sqrt(s)"),
}
NAMES = {"gyro": "Gyroscope", "accel": "Accelerometer", "mag": "Magnetometer"}


def _v(x, unit: str = "") -> str:
    if x is None:
        return "—"
    text = f"{x:.3g}"
    return f"{text} {unit}".rstrip()


def _minutes(seconds) -> str:
    if seconds is None:
        return "—"
    return f"{seconds / 60:.1f} min" if seconds >= 60 else f"{seconds:.0f} s"


def markdown(report: dict) -> str:
    lines = [f"# Noise report: {report['source'] or 'recording'}", "",
             f"{report['samples']:,} samples at {report['rate_hz']:g} Hz, {_minutes(report['duration_s'])}.", ""]
    still = report.get("still")
    if still is not None:
        lines += [f"Still: {still['windows'] - still['moving_windows']} of {still['windows']} windows of "
                  f"{still['window_s']:g} s at rest (the rest detector's thresholds).", ""]
    if report["warnings"]:
        lines += ["## Warnings", ""] + [f"- {w}" for w in report["warnings"]] + [""]
    for name, sensor in report["sensors"].items():
        white_u, bias_u, walk_u = UNITS[name]
        s = sensor["summary"]
        lines += [f"## {NAMES[name]}", ""]
        if name == "gyro":
            lines += [f"- angle random walk: **{_v(s['arw_deg_rth'], 'deg/sqrt(h)')}** "
                      f"(noise density {_v(s['density_dps_rthz'], 'dps/sqrt(Hz)')}, one-sided)",
                      f"- bias instability: **{_v(s['bias_instability_deg_h'], 'deg/h')}** at tau = "
                      f"{_v(s['bias_instability_tau_s'], 's')}",
                      f"- rate random walk: {_v(s['rrw_deg_h_rth'], 'deg/h/sqrt(h)')}"]
        elif name == "accel":
            lines += [f"- velocity random walk: **{_v(s['vrw_mps_rth'], 'm/s/sqrt(h)')}** "
                      f"(noise density {_v(s['density_ug_rthz'], 'ug/sqrt(Hz)')}, one-sided)",
                      f"- bias instability: **{_v(s['bias_instability_ug'], 'ug')}** at tau = "
                      f"{_v(s['bias_instability_tau_s'], 's')}",
                      f"- acceleration random walk: {_v(s['random_walk'], walk_u)}"]
        else:
            lines += [f"- white noise: **{_v(s['density_one_sided'], 'uT/sqrt(Hz)')}** (one-sided density)",
                      f"- bias instability: {_v(s['bias_instability'], bias_u)} at tau = "
                      f"{_v(s['bias_instability_tau_s'], 's')}"]
        sheet = s["datasheet"]
        if sheet["board_over_datasheet"] is not None:
            lines.append(f"- datasheet ({sheet['part']}): {sheet['says']}; this board: "
                         f"{sheet['board_over_datasheet']:.2f} x the datasheet")
        else:
            lines.append(f"- datasheet ({sheet['part']}): {sheet['says']}")
        lines += ["", f"| axis | N ({white_u}) | B ({bias_u}) | tau of B | K ({walk_u}) | Allan minimum (rel. error) |",
                  "| --- | --- | --- | --- | --- | --- |"]
        for ax, a in sensor["axes"].items():
            m = a["minimum"]
            lines.append(f"| {ax} | {_v(a['white'])} | {_v(a['bias_instability'])} | "
                         f"{_v(a['bias_instability_tau_s'], 's')} | {_v(a['random_walk'])} | "
                         f"{_v(m['adev'])} at {_v(m['tau_s'], 's')} (±{m['rel_error']:.0%}) |")
        needs, enough = s["needs_s"], s["enough"]
        lines += ["", "Still recording needed (to about 10 % for N, 25 % for B and K; the worst axis): " + "; ".join(
            f"{k.replace('_', ' ')} {_minutes(v)} ({'have it' if enough[k] else 'not reached: longer'})"
            for k, v in needs.items()), ""]
    if report["filter_parameters"]:
        lines += ["## Filter parameters the noise implies", "",
                  "`--apply --device NAME` makes the gateway's filters take those marked so (`--no-noise-settings`: not).", "",
                  "| parameter | current | implied | taken | why |", "| --- | --- | --- | --- | --- |"]
        for p in report["filter_parameters"]:
            taken = "with --apply" if p.get("applies") else "advice only"
            lines.append(f"| `{p['parameter']}` | {_v(p['current'])} | {_v(p['implied'])} | {taken} | {p['why']} |")
        lines.append("")
    lines += [f"Conventions: {report['conventions']}.", ""]
    return "\n".join(lines)

