"""`imuscope noise RECORDING [--format md|json] [-o FILE] [--plot FILE.png|.svg]`: the noise report of a
recording (CSV v1 or MCAP) of the board lying still: Allan deviation and its read-offs, Welch PSD,
the datasheets beside them, and the filter parameters the noise implies (gateway/analysis/noise_report.py).

Exit status: 0 done, 1 the input cannot be read or the output written, 2 a bad argument or a
recording that cannot give a report (too short, no sensor columns).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import RuntimeFailure, UsageError
from ..outputs.csv_recording import RecordingError
from .errors import Parser, fail

PROG = "imuscope noise"


def noise_parser() -> Parser:
    p = Parser(prog=PROG, description="Noise report of a recording of the board lying still (a few minutes at "
                                      "least, an hour for the bias instability): overlapping Allan deviation per "
                                      "axis with the IEEE 952 read-offs, Welch PSD, datasheet comparison, and "
                                      "the filter parameters the noise implies.")
    p.add_argument("recording", type=Path, metavar="RECORDING", nargs="?",
                   help="FILE.csv (recording CSV v1) or FILE.mcap")
    p.add_argument("--format", choices=("md", "json"), default="md", help="report format (default: md)")
    p.add_argument("-o", "--output", type=Path, metavar="FILE", help="write the report here (default: stdout)")
    p.add_argument("--plot", type=Path, metavar="FILE", action="append", default=[],
                   help="also draw the Allan deviations and PSDs: FILE.png or FILE.svg (needs matplotlib: "
                        "pip install 'imuscope[plots]'); repeatable")
    p.add_argument("--force", action="store_true", help="overwrite -o / --plot files that exist")
    p.add_argument("--apply", action="store_true",
                   help="save the figures and the implied filter parameters beside the device's calibration "
                        "(DEVICE.noise.json; needs --device)")
    p.add_argument("--undo", action="store_true", help="take the last --apply of --device back (no RECORDING)")
    p.add_argument("--device", metavar="NAME", help="the device (calibration name) for --apply / --undo")
    return p


def run_noise(argv: list[str]) -> int:
    from ..analysis.noise_input import read_sensors
    from ..analysis.noise_report import NoiseReportError, noise_report
    from ..analysis.noise_markdown import markdown
    from ..calibration import noise_settings
    from ..calibration.errors import CalibrationError
    parser = noise_parser()
    args = parser.parse_args(argv)
    if (args.apply or args.undo) and not args.device:
        parser.error("--apply / --undo need --device NAME (the device's calibration name, e.g. sim, ttyACM0)")
    if args.undo:
        if args.recording is not None or args.apply:
            parser.error("--undo takes no RECORDING and no --apply")
        try:
            print(f"{PROG}: {noise_settings.undo(args.device)}", file=sys.stderr)
        except CalibrationError as exc:
            return fail(PROG, RuntimeFailure(str(exc)))
        return 0
    if args.recording is None:
        parser.error("give a RECORDING (a still recording, CSV or MCAP)")
    if not args.recording.is_file():
        parser.error(f"{args.recording}: no such file")
    for out in ([args.output] if args.output else []) + args.plot:
        if out.exists() and not args.force:
            parser.error(f"{out}: already exists; not overwriting it (pass --force)")
        if not out.parent.is_dir():
            parser.error(f"{out}: no such directory: {out.parent}")
    for plot in args.plot:
        if plot.suffix.lower() not in (".png", ".svg"):
            parser.error(f"--plot {plot}: give a .png or .svg name")
    if args.plot:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            parser.error("--plot needs matplotlib: pip install 'imuscope[plots]' (or leave --plot out)")
    try:
        t_s, arrays = read_sensors(args.recording)
        report = noise_report(t_s, arrays, source=args.recording.name)
    except RecordingError as exc:
        return fail(PROG, RuntimeFailure(str(exc)))
    except NoiseReportError as exc:
        return fail(PROG, UsageError(f"{args.recording}: {exc}"))
    except OSError as exc:
        return fail(PROG, exc)
    text = json.dumps(report, indent=1) + "\n" if args.format == "json" else markdown(report)
    try:
        if args.output is not None:
            args.output.write_text(text, encoding="utf-8")
        else:
            sys.stdout.write(text)
        for plot in args.plot:
            from ..analysis.noise_plot import draw
            draw(report, plot)
    except OSError as exc:
        return fail(PROG, exc)
    for warning in report["warnings"]:
        print(f"{PROG}: warning: {warning}", file=sys.stderr)
    if args.apply:
        try:
            saved = noise_settings.save(noise_settings.from_report(args.device, report))
        except CalibrationError as exc:
            return fail(PROG, RuntimeFailure(str(exc)))
        print(f"{PROG}: saved the noise settings of device {args.device!r} to {saved} "
              f"(undo: {PROG} --undo --device {args.device})", file=sys.stderr)
    return 0
