"""`python -m gateway calibrate ...`: the calibration procedure on the command line.

    python -m gateway calibrate [--source SPEC | --from-recording FILE] [--device NAME]
                                [--steps gyro,accel,mag] [--out FILE] [--mounting ALIGN]
                                [--heading-offset DEG] [--timeout S] [--accept-poor]
    python -m gateway calibrate --show FILE_OR_DEVICE [--export adafruit|motioncal]
    python -m gateway calibrate --import adafruit|motioncal FILE|- (--device NAME | --out FILE)

Runs the steps in order (gyro: keep still; accel: six faces; mag: sweep), drawing a progress bar
on stderr (plain carriage-return updates), prints the quality figures, and saves the device's file
(see gateway/calibration/store.py: the previous calibration is kept as FILE.1). Parts not in
--steps are kept from the device's existing file. `--steps none` with --mounting /
--heading-offset only changes the mounting.

`--export FORMAT` prints the calibration (the one shown, or the one just saved) in the form the
sketches' users paste (Adafruit_Sensor_Calibration, or MotionCal as the Adafruit_AHRS sketches take
it; gateway/calibration/sketch_formats.py); `--import FORMAT FILE` (`-`: stdin) reads such values
into the device's file, keeping the parts they do not carry.

Bad arguments give one line on stderr and exit status 2; a calibration that cannot complete (the
recording ended, a poor sweep, a timeout, Ctrl-C) one line and status 1; nothing is saved then.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import sys
import time
from pathlib import Path

from .stop_signals import cancel_on_stop_signals
from ..calibration import Calibration, CalibrationError, CalibrationSession, store
from ..calibration.mounting import ALIGNMENTS
from ..calibration.sketch_formats import FORMATS as SKETCH_FORMATS
from ..calibration.session import STEPS
from ..option_types import number_in
from .errors import EXIT_RUNTIME, Parser
from ..sample import ImuSample
from ..units import mps2_to_g

PROG = "python -m gateway calibrate"
BAR_WIDTH = 30


def _steps(text: str) -> tuple[str, ...]:
    if text.strip().lower() in ("", "none"):
        return ()
    out = tuple(s.strip().lower() for s in text.split(",") if s.strip())
    for s in out:
        if s not in STEPS:
            raise argparse.ArgumentTypeError(f"unknown step {s!r}; choose from {','.join(STEPS)} or none")
    return out


_degrees = number_in(-math.inf, math.inf, "a number of degrees")
_seconds = number_in(0, math.inf, "a number of seconds", low_excluded=True)


def calibrate_parser() -> Parser:
    p = Parser(prog=PROG, formatter_class=argparse.RawDescriptionHelpFormatter,
               description="Calibrates the IMU (gyro offset, accelerometer six positions, magnetometer sweep, "
                           "mounting) and saves it per device.",
               epilog="mounting alignments (object x, y, z = these board axes):\n  " +
                      " ".join(sorted(ALIGNMENTS)) + "\n")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--source", metavar="SPEC", help="a live source (see python -m gateway --help); default auto")
    src.add_argument("--from-recording", metavar="FILE", type=Path, help="replay a recording CSV instead")
    src.add_argument("--show", metavar="FILE_OR_DEVICE", help="print a calibration (a file, or a device's) and exit")
    src.add_argument("--import", nargs=2, metavar=("FORMAT", "FILE"), dest="import_from",
                     help=f"read a calibration in FORMAT ({' or '.join(SKETCH_FORMATS)}) from FILE (- for stdin) "
                          "into the device's file (--device or --out); parts it does not carry are kept")
    p.add_argument("--export", choices=SKETCH_FORMATS, metavar="FORMAT",
                   help=f"also print the calibration (with --show: instead of JSON) as {' or '.join(SKETCH_FORMATS)} "
                        "users paste it into their sketch")
    p.add_argument("--device", metavar="NAME", help="the device's name (its file: <config>/calibration/NAME.json)")
    p.add_argument("--steps", type=_steps, default=STEPS, metavar="LIST",
                   help="comma-separated, in order gyro,accel,mag (default: all); 'none' to edit the mounting only")
    p.add_argument("--out", metavar="FILE", type=Path, help="write here instead of the device's file")
    p.add_argument("--mounting", metavar="ALIGN", help="board alignment on the object, e.g. +x+y+z, +y-x+z")
    p.add_argument("--heading-offset", metavar="DEG", type=_degrees, help="added to the reported heading, degrees")
    p.add_argument("--timeout", metavar="S", type=_seconds, help="give up a live calibration after S seconds")
    p.add_argument("--accept-poor", action="store_true", help="save a magnetometer sweep that fails the quality limits")
    p.add_argument("--full-accel", action="store_true",
                   help="fit a full 3x3 accelerometer matrix (needs 3+ extra still poses besides the six faces)")
    return p


class ProgressBar:
    """`[#####.....]  45% accel: ...` redrawn in place with \\r, at most every `interval_s` of wall time
    (and whenever the phase or the whole percent changes)."""

    def __init__(self, stream, interval_s: float = 0.1) -> None:
        self.stream = stream
        self.interval_s = interval_s
        self._last_key = None
        self._last_t = 0.0
        self._len = 0
        self.draws = 0

    def update(self, status: dict, force: bool = False) -> None:
        pct = int(status["overall"] * 100)
        key = (status["phase"], pct)
        now = time.monotonic()
        if key == self._last_key and (force or now - self._last_t < self.interval_s):
            return
        self._last_key, self._last_t = key, now
        filled = int(round(status["overall"] * BAR_WIDTH))
        line = f"[{'#' * filled}{'.' * (BAR_WIDTH - filled)}] {pct:3d}% {status['message']}"
        pad = max(0, self._len - len(line))
        self.stream.write("\r" + line + " " * pad)
        self.stream.flush()
        self._len = len(line)
        self.draws += 1

    def close(self) -> None:
        if self.draws:
            self.stream.write("\n")
            self.stream.flush()


def _print_quality(session: CalibrationSession, out) -> None:
    if session.gyro_offset is not None:
        g = [math.degrees(v) for v in session.gyro_offset]
        print(f"gyro offset: {g[0]:+.3f} {g[1]:+.3f} {g[2]:+.3f} dps", file=out)
    if session.accel_fit is not None:
        f = session.accel_fit
        q = f.quality
        o = [1000.0 * mps2_to_g(v) for v in f.offset_mps2]  # mg
        scale = "matrix" if f.scale is None else " ".join(f"{v:.4f}" for v in f.scale)
        check = (f"residual rms {q['residual_rms_mg']:.1f} mg, max {q['residual_max_mg']:.1f} mg "
                 f"over {q['poses']} poses"
                 if q["poses"] > 6 else "no extra still poses to check the fit against")
        print(f"accel offset: {o[0]:+.1f} {o[1]:+.1f} {o[2]:+.1f} mg, scale: {scale}; {check}; "
              f"largest face tilt {q['max_face_tilt_deg']:.1f} deg", file=out)
    if session.mag_fit is not None:
        f = session.mag_fit
        q = f.quality
        h = f.hard_iron_uT
        print(f"mag hard iron: {h[0]:+.1f} {h[1]:+.1f} {h[2]:+.1f} uT, field {q['field_uT']:.1f} uT; "
              f"gaps {q['gaps_pct']:.0f} %, fit error {q['fit_error_pct']:.1f} %, spread {q['spread_pct']:.1f} % "
              f"(uncorrected {q['uncorrected_spread_pct']:.0f} %), wobble {q['wobble_pct']:.1f} %, "
              f"{q['points']} points: {'ok' if q['ok'] else 'POOR: ' + '; '.join(q['problems'])}", file=out)


def run_calibrate(argv: list[str]) -> int:
    parser = calibrate_parser()
    args = parser.parse_args(_join_signed_values(list(argv)))
    if args.show is not None:
        return _show(args.show, parser, args.export)
    if args.import_from is not None and args.import_from[0] not in SKETCH_FORMATS:
        parser.error(f"--import: unknown format {args.import_from[0][:40]!r}; choose from {', '.join(SKETCH_FORMATS)}")
    try:
        if args.mounting is not None:
            from ..calibration.mounting import normalize_name
            normalize_name(args.mounting)
        if args.device is not None:
            store.file_name(args.device)
    except CalibrationError as exc:
        parser.error(str(exc))
    if not args.steps and args.mounting is None and args.heading_offset is None:
        parser.error("nothing to do: --steps none needs --mounting or --heading-offset")
    if args.from_recording is not None and args.timeout is not None:
        parser.error("--timeout is for a live --source")
    if args.device is None and args.out is None:
        parser.error("give --device NAME (or --out FILE) to say whose calibration this is")
    device = args.device or args.out.stem
    target = args.out if args.out is not None else store.device_path(device)
    try:
        base = store.load(target) if target.exists() else None
    except CalibrationError as exc:
        print(f"{PROG}: error: {exc} (move it away to start afresh)", file=sys.stderr)
        return EXIT_RUNTIME
    if base is not None and args.device is not None and base.device != args.device:
        print(f"{PROG}: error: {target}: belongs to device {base.device!r}, not {args.device!r}", file=sys.stderr)
        return EXIT_RUNTIME
    if args.import_from is not None:
        return _import(args, device, target, base)
    session = CalibrationSession(args.steps, device=device, accel_full=args.full_accel)
    if args.steps:
        bar = ProgressBar(sys.stderr)
        try:
            if args.from_recording is not None:
                _from_recording(args.from_recording, session, bar)
            else:
                code = _live(args.source or "auto", session, bar, args.timeout, parser)
                if code:
                    return code
            if session.phase == "mag":  # the input ran out during the sweep: fit what there is
                session.finish_mag()
        except CalibrationError as exc:
            bar.close()
            print(f"{PROG}: error: {exc}; nothing saved", file=sys.stderr)
            return EXIT_RUNTIME
        except KeyboardInterrupt:
            bar.close()
            print(f"{PROG}: interrupted; nothing saved", file=sys.stderr)
            return EXIT_RUNTIME
        bar.update(session.report(), force=True)
        bar.close()
        if not session.done:
            print(f"{PROG}: error: the input ended during the {session.phase} step ({session.message()}); "
                  "nothing saved", file=sys.stderr)
            return EXIT_RUNTIME
        _print_quality(session, sys.stdout)
        if session.mag_fit is not None and not args.accept_poor:
            try:  # the dashboard's check (live_calibration: finish_mag(require_good=True)), with its advice
                session.mag_fit.require_good()
            except CalibrationError as exc:
                print(f"{PROG}: error: {exc}; then sweep again (or pass --accept-poor); nothing saved", file=sys.stderr)
                return EXIT_RUNTIME
    cal = session.result(base if base is not None else Calibration(device=device))
    cal.device = device
    cal.created_unix_s = time.time()
    cal.set_mounting(args.mounting, args.heading_offset)
    try:
        path = store.save(cal, target)
    except CalibrationError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_RUNTIME
    backup = store.backup_path(path)
    note = f" (previous kept as {backup})" if base is not None else ""
    print(f"calibration of {device!r} ({', '.join(cal.parts) or 'nothing'}) saved to {path}{note}")
    return _export(cal, args.export)


def _export(cal: Calibration, fmt: str | None) -> int:
    """Prints `cal` in a sketch's form (nothing for None); a calibration with nothing to export is an error."""
    if fmt is None:
        return 0
    from ..calibration.sketch_formats import export_text
    try:
        sys.stdout.write(export_text(cal, fmt))
    except CalibrationError as exc:
        print(f"{PROG}: error: --export {fmt}: {exc}", file=sys.stderr)
        return EXIT_RUNTIME
    return 0


MAX_IMPORT_BYTES = 4 * 2**20  # what --import reads at most


def _import(args, device: str, target: Path, base: Calibration | None) -> int:
    """`--import FORMAT FILE|-`: the values into the device's file (the other parts kept), then saved."""
    from ..calibration.sketch_formats import import_bytes, to_calibration
    fmt, source = args.import_from
    name = "stdin" if source == "-" else source
    try:
        if source == "-":
            data = sys.stdin.buffer.read(MAX_IMPORT_BYTES + 1)
        else:
            with open(source, "rb") as f:
                data = f.read(MAX_IMPORT_BYTES + 1)
    except OSError as exc:
        print(f"{PROG}: error: --import: {name}: cannot read: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_RUNTIME
    if len(data) > MAX_IMPORT_BYTES:  # a pasted sketch or a console print is a few KiB (/dev/zero is not)
        print(f"{PROG}: error: --import: {name}: larger than {MAX_IMPORT_BYTES // 2**20} MiB: not a calibration; "
              "nothing saved", file=sys.stderr)
        return EXIT_RUNTIME
    try:
        cal = to_calibration(import_bytes(data, fmt), base if base is not None else Calibration(device=device))
        cal.device = device
        cal.created_unix_s = time.time()
        cal.set_mounting(args.mounting, args.heading_offset)
        path = store.save(cal, target)
    except CalibrationError as exc:
        print(f"{PROG}: error: --import {fmt}: {name}: {exc}; nothing saved", file=sys.stderr)
        return EXIT_RUNTIME
    note = f" (previous kept as {store.backup_path(path)})" if base is not None else ""
    print(f"calibration of {device!r} ({', '.join(cal.parts) or 'nothing'}) imported from {name} ({fmt}), "
          f"saved to {path}{note}")
    return _export(cal, args.export)


def _join_signed_values(argv: list[str]) -> list[str]:
    """`--mounting -x-y+z` and `--heading-offset -30`: argparse would take a value starting with "-"
    for an option; glue it to its option (`--mounting=-x-y+z`)."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] in ("--mounting", "--heading-offset") and i + 1 < len(argv) and argv[i + 1].startswith("-") \
                and not argv[i + 1].startswith("--"):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
            continue
        out.append(argv[i])
        i += 1
    return out


def _show(what: str, parser: Parser, export: str | None = None) -> int:
    path = Path(what)
    try:
        if not path.exists() and "/" not in what and not what.endswith(".json"):
            path = store.device_path(what)
        cal = store.load(path)
    except CalibrationError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_RUNTIME
    if export is not None:
        return _export(cal, export)
    print(json.dumps(cal.to_json(), indent=2))
    return 0


def _from_recording(path: Path, session: CalibrationSession, bar: ProgressBar) -> None:
    from ..outputs.csv_recording import RecordingError, read_recording
    try:
        for sample, _ in read_recording(path):
            if not sample.has_raw:
                raise CalibrationError(f"{path}: rows without accelerometer/gyro values cannot calibrate")
            bar.update(session.feed(sample))
            if session.done:
                return
    except RecordingError as exc:
        raise CalibrationError(str(exc)) from None


def _live(spec: str, session: CalibrationSession, bar: ProgressBar, timeout_s: float | None, parser: Parser) -> int:
    from ..sources import SourceError, SourceStatus, open_source
    try:
        source, choice = open_source(spec)
    except SourceError as exc:
        parser.error(str(exc))
    print(f"imuscope: {choice}", file=sys.stderr, flush=True)

    async def run() -> str | None:
        task = asyncio.current_task()
        loop = asyncio.get_running_loop()
        cancel_on_stop_signals(task, loop)  # (Windows' loop has no add_signal_handler)
        deadline = None if timeout_s is None else loop.time() + timeout_s
        agen = source.events()
        try:
            async with asyncio.timeout_at(deadline):  # fires also while the source sends nothing
                async for event in agen:
                    if isinstance(event, SourceStatus):
                        if event.state in ("lost", "ended"):
                            return f"source {event.state}: {event.detail}"
                        continue
                    if isinstance(event, ImuSample) and event.has_raw:  # (a SourceFormat is no sample)
                        bar.update(session.feed(event))
                    if session.done:
                        return None
        except TimeoutError:
            return f"timed out after {timeout_s:g} s in the {session.phase} step"
        finally:
            await agen.aclose()
        return None

    try:
        problem = asyncio.run(run())
    except asyncio.CancelledError:
        bar.close()
        print(f"{PROG}: interrupted; nothing saved", file=sys.stderr)
        return EXIT_RUNTIME
    finally:
        source.close()
    if problem is not None and not session.done and session.phase != "mag":
        bar.close()
        print(f"{PROG}: error: {problem}; nothing saved", file=sys.stderr)
        return EXIT_RUNTIME
    return 0
