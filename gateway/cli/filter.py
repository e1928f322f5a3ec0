"""`python -m gateway filter IN.csv -o OUT.csv [--filter NAME]`: runs an orientation filter over a
recording and writes t,qw,qx,qy,qz. Failures go out through `cli_errors` (`Parser.error`, `fail`)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ..errors import UsageError
from ..filters import DEFAULT_FILTER, FILTERS, make_filter
from ..outputs.csv_recording import QUAT_COLUMNS, RecordingError
from .errors import Parser, fail

BLOCK_ROWS = 8192  # rows formatted or encoded at a time
FILTER_ROWS = 8 * BLOCK_ROWS  # rows filtered at a time (a multiple of BLOCK_ROWS: the same blocks written)


def filter_parser() -> Parser:
    p = Parser(prog="python -m gateway filter",
               description="Runs an orientation filter over a recording CSV and writes t,qw,qx,qy,qz, "
                           "one row per input row.")
    p.add_argument("input", metavar="IN", help="a recording with sensor values: FILE.csv (CSV v1) or FILE.mcap "
                   "(FILE.mcap#/TOPIC: which sensor_msgs/msg/Imu topic; its raw fields are filtered)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT",
                   help="OUT.csv: t,qw,qx,qy,qz per row; OUT.mcap: the recording with this filter's orientation")
    p.add_argument("--filter", default=DEFAULT_FILTER, choices=sorted(FILTERS),
                   help=f"filter to run (default: {DEFAULT_FILTER})")
    p.add_argument("--force", action="store_true", help="overwrite OUT.csv if it exists")
    return p


def run_filter(argv: list[str]) -> int:
    import numpy as np

    from ..outputs.csv_recording import write_exact
    from ..outputs.mcap_reader import split_topic
    from ..outputs.recording_columns import read_columns
    from ..read_ahead import ReadAhead
    from ..sample import first_bad_row

    parser = filter_parser()
    args = parser.parse_args(argv)
    source, topic = split_topic(args.input)
    args.input = Path(source)
    if args.output.exists() and not args.force:
        parser.error(f"{args.output} already exists; not overwriting it (pass --force)")
    if args.output.resolve() == args.input.resolve():
        parser.error("the output would overwrite the input")
    if not args.output.parent.is_dir():
        parser.error(f"{args.output}: no such directory: {args.output.parent}")
    orientation_filter = make_filter(args.filter)
    partial = args.output.with_name(args.output.name + ".partial")
    try:
        rec = read_columns(args.input, topic)
        for note in rec.notes:
            print(f"{parser.prog}: {args.input.name}: {note}", file=sys.stderr)
        missing = np.flatnonzero(~np.isfinite(rec.accel_mps2).all(axis=1) | ~np.isfinite(rec.gyro_radps).all(axis=1))
        if len(missing):
            raise RecordingError(f"{_where(args.input, rec, missing[0])}: no accelerometer/gyro values to filter")
        # (an MCAP's reader has refused such rows already, and counted them in its notes)
        bad = None if rec.format == "mcap" else first_bad_row(rec.t_s, rec.accel_mps2, rec.gyro_radps, rec.mag_uT)
        if bad is not None:  # a value no sensor of the board can read: refused, never filtered into NaN
            raise RecordingError(f"{_where(args.input, rec, bad[0])}: {bad[1]} (beyond the sensors' limits)")
        # filtered a block at a time in a worker thread while the block before is written here (the
        # writer's zstd and pyarrow's CSV text release the GIL; VQF's batch update holds it)
        with ReadAhead(_filtered_blocks(orientation_filter, rec), depth=2) as blocks:
            if args.output.suffix.lower() == ".mcap":  # the recording again, with this filter's orientation
                from ..outputs.markers import copy_markers_into
                from ..outputs.mcap_recording import McapBlockWriter
                with McapBlockWriter(partial, source={"kind": "recording", "spec": args.input.name,
                                                      "description": f"filtered with {args.filter}"}) as w:
                    for lo, q in blocks:
                        for at in range(0, len(q), BLOCK_ROWS):
                            a, b = lo + at, lo + at + BLOCK_ROWS
                            w.write_block(np.column_stack([rec.t_s[a:b], rec.accel_mps2[a:b], rec.gyro_radps[a:b],
                                                           rec.mag_uT[a:b], q[at:at + BLOCK_ROWS]]))
                    copy_markers_into(w, args.input)  # the recording's markers too
            else:
                with open(partial, "w", encoding="ascii", newline="") as out:
                    out.write("t," + ",".join(QUAT_COLUMNS) + "\n")
                    for lo, q in blocks:  # the exact floats (shortest repr)
                        for at in range(0, len(q), BLOCK_ROWS):
                            write_exact(out, np.column_stack([rec.t_s[lo + at:lo + at + BLOCK_ROWS],
                                                              q[at:at + BLOCK_ROWS]]))
        os.replace(partial, args.output)
    except RecordingError as exc:  # the input is no recording the filter can run over
        partial.unlink(missing_ok=True)
        return fail(parser.prog, UsageError(str(exc)))
    except OSError as exc:
        partial.unlink(missing_ok=True)
        return fail(parser.prog, exc)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    print(f"{len(rec.t_s)} rows filtered with {args.filter} -> {args.output}", file=sys.stderr)
    return 0


def _filtered_blocks(orientation_filter, rec):
    """(first row, N x 4 orientations) per FILTER_ROWS rows: the floats of one `run_batch` over all
    the rows (`start_batches` takes what the filter needs from all of them, VQF's sample time)."""
    import numpy as np

    orientation_filter.start_batches(rec.t_s)
    for lo in range(0, len(rec.t_s), FILTER_ROWS):
        hi = lo + FILTER_ROWS
        yield lo, np.asarray(orientation_filter.run_batch(rec.t_s[lo:hi], rec.gyro_radps[lo:hi],
                                                          rec.accel_mps2[lo:hi], rec.mag_uT[lo:hi]))


def _where(path: Path, rec, row: int) -> str:
    """A row for people: the CSV line, or the MCAP topic's message and its time."""
    topic = getattr(rec, "topic", None)
    if topic is None:
        return f"{path}:{row + 2}"
    return f"{path}: {topic} message {row + 1} (t={float(rec.t_s[row]):.6f} s)"
