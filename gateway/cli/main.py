"""Command line: `python -m gateway [options]` runs the gateway; `python -m gateway filter ...`
runs a filter over a recording. Bad arguments give one line on stderr and exit status 2, a runtime
failure one line and status 1: every failure goes out through `cli_errors` (`Parser.error`, `fail`)."""

from __future__ import annotations

import argparse
import gc
import sys
from pathlib import Path

from .. import __version__
from ..option_types import PORT_NUMBER
from .errors import Parser, fail
from ..errors import ImuscopeError, RuntimeFailure, UsageError

GATEWAY_PROG = "imuscope"  # the runtime failures' prefix, like the console's lines


def _scenarios_help() -> str:
    """The simulator's scenarios for --help, from its registry (gateway.sources.simulator.SCENARIOS)."""
    import inspect
    from ..sources.simulator import SCENARIOS, Simulator
    default = inspect.signature(Simulator).parameters["scenario"].default
    names = ", ".join(f"{n} (default)" if n == default else n for n in SCENARIOS)
    return f"\n  simulator scenarios (sim:SCENARIO, firmware-sim:SCENARIO): {names}\n"


def gateway_parser() -> Parser:
    from ..filters import DEFAULT_FILTER, FILTERS
    from ..sources import SPEC_HELP
    p = Parser(
        prog="python -m gateway",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="imuscope gateway: reads an IMU, fuses its orientation, serves the live dashboard "
                    "(http://HOST:PORT/), the WebSocket (/ws) and a health check (/healthz).",
        epilog="sources (--source SPEC):\n" + SPEC_HELP.split("\n", 1)[1] + _scenarios_help() +
               "\nsubcommands:\n  python -m gateway filter IN.csv -o OUT.csv [--filter NAME]\n"
               "                                runs a filter over a recording (see `filter --help`)\n"
               "  python -m gateway calibrate ...  calibrates gyro, accelerometer, magnetometer, mounting\n"
               "                                (see `calibrate --help`)\n"
               "  python -m gateway flash [--port PATH] [--legacy] [--baud N]\n"
               "                                builds the firmware, uploads it with avrdude, reads its INFO\n"
               "                                (see `flash --help`)\n"
               "  python -m gateway export IN -o OUT [--force]\n"
               "                                CSV v1 <-> MCAP (see `export --help`)\n"
               "  python -m gateway noise RECORDING [--format md|json] [--plot FILE.png]\n"
               "                                noise report of a still recording (see `noise --help`)\n",
    )
    p.add_argument("--version", action="version", version=f"imuscope {__version__}")
    p.add_argument("--source", action="append", metavar="[NAME=]SPEC",
                   help="where samples come from (default: auto); repeat it for several devices at once, each a "
                        "named stream (/ws?stream=NAME; default names from the source kind)")
    p.add_argument("--host", default=None,
                   help="address to listen on (default: 127.0.0.1, this machine only; with --share: 0.0.0.0)")
    p.add_argument("--port", type=PORT_NUMBER, default=8080, help="port to listen on; 0 picks a free one (default: 8080)")
    p.add_argument("--filter", default=DEFAULT_FILTER, choices=sorted(FILTERS),
                   help=f"orientation filter for raw sensor sources (default: {DEFAULT_FILTER})")
    from ..decoders.sketch_lines import DEFAULT_EULER_ORDER, EULER_ORDERS
    p.add_argument("--euler-order", default=DEFAULT_EULER_ORDER, choices=sorted(EULER_ORDERS),
                   help="the order of the angles of a sketch's `Orientation:` lines: "
                        + "; ".join(f"{k}: {v}" for k, v in EULER_ORDERS.items()) + f" (default: {DEFAULT_EULER_ORDER})")
    p.add_argument("--record", metavar="FILE", type=Path,
                   help="write every sample to FILE: MCAP for a .mcap name, else recording CSV v1 (see README)")
    p.add_argument("--recordings-dir", metavar="DIR", type=Path, default=None,
                   help="where the dashboard's recordings go (default: `recordings` in this OS's data folder: "
                        "Linux $XDG_DATA_HOME/imuscope or ~/.local/share/imuscope, macOS ~/Library/Application "
                        "Support/imuscope, Windows %%LOCALAPPDATA%%\\imuscope); created by the first recording")
    p.add_argument("--record-raw", metavar="FILE", type=Path,
                   help="keep every byte read from a serial port, exactly as it came (replay: raw:FILE)")
    p.add_argument("--share", action="store_true",
                   help="let others watch: listen beyond loopback and print a viewer link with a token; "
                        "only the operator (operator link, or this machine) controls the gateway")
    p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                   help="another web origin allowed to open the WebSocket (repeatable), e.g. https://imu.example.org")
    p.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                   help="another host name this gateway answers to (repeatable; IP addresses, localhost and this "
                        "machine's names always work), e.g. the name a reverse proxy passes on; '*' for any")
    from ..serve.admission import DEFAULT_MAX_VIEWERS
    p.add_argument("--max-viewers", type=int, default=DEFAULT_MAX_VIEWERS, metavar="N",
                   help=f"viewer connections beyond N are refused with 503 (default: {DEFAULT_MAX_VIEWERS}); the "
                        "operator has a reserve of its own")
    p.add_argument("--max-per-client", type=int, default=None, metavar="N",
                   help="WebSocket connections one client address may hold (default: 16 with --share or a "
                        "non-loopback --host, else no cap)")
    p.add_argument("--trusted-proxy", action="append", default=[], metavar="ADDRESS",
                   help="a reverse proxy (address or network) whose X-Forwarded-For names the client; repeatable")
    p.add_argument("--tls-cert", type=Path, metavar="PEM", help="serve https/wss with this certificate chain")
    p.add_argument("--tls-key", type=Path, metavar="PEM", help="the private key of --tls-cert")
    p.add_argument("--device", metavar="NAME",
                   help="calibration to use: the device's file in the calibration directory "
                        "(default: named after the source, e.g. sim, ttyACM0)")
    p.add_argument("--calibration", metavar="FILE", type=Path,
                   help="calibration file to use (and to save to from the dashboard)")
    p.add_argument("--no-noise-settings", action="store_true",
                   help="run the filters with their defaults, not the device's noise settings "
                        "(`imuscope noise --apply`; the file stays)")
    p.add_argument("--force", action="store_true", help="let --record / --record-raw overwrite an existing file")
    from ..device import settings as device_settings
    from ..outputs import foxglove_live, mqtt as mqtt_publisher
    device_settings.add_arguments(p)
    mqtt_publisher.add_arguments(p)
    foxglove_live.add_arguments(p)
    from ..outputs import lsl, osc
    lsl.add_arguments(p)
    osc.add_arguments(p)
    return p


SUBCOMMANDS = ("filter", "export", "calibrate", "noise", "flash")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        return _dispatch(argv)
    except OSError as exc:  # a path the system refuses on any command (a name too long...): one line
        sub = argv[0] if argv and argv[0] in SUBCOMMANDS else None
        return fail(f"python -m gateway {sub}" if sub else GATEWAY_PROG, exc)


def _dispatch(argv: list[str]) -> int:
    if argv and argv[0] == "filter":
        from .filter import run_filter
        return run_filter(argv[1:])
    if argv and argv[0] == "export":
        from .export import run_export
        return run_export(argv[1:])
    if argv and argv[0] == "calibrate":
        from .calibrate import run_calibrate
        return run_calibrate(argv[1:])
    if argv and argv[0] == "noise":
        from .noise import run_noise
        return run_noise(argv[1:])
    if argv and argv[0] == "flash":
        from .flash import run_flash
        return run_flash(argv[1:])
    return run_gateway(argv)


def run_gateway(argv: list[str]) -> int:
    """The phases: options checked into one value, the TLS context, the streams opened (one
    clean-up path), then served until Ctrl-C; every line for the console from `console`."""
    import asyncio  # (here, not at the top: `filter` and `export` start without it)

    from .stop_signals import cancel_on_stop_signals
    from ..serve.server import WEB_ROOT, serve_streams
    from . import console
    from .options import gateway_options
    from .streams import open_streams, start_lab_outputs

    parser = gateway_parser()
    options = gateway_options(parser, argv)
    ssl_context = _tls_context(options, parser)
    try:
        streams = open_streams(options, WEB_ROOT)
    except UsageError as exc:  # every source opened so far is closed
        parser.error(str(exc))
    access, admission = _access(options), _admission(options)
    if not options.share and options.exposed:
        console.say(console.exposed_without_share(options.host))
    lab_outputs: list = []  # LSL outlets and OSC senders, one per stream

    def ready(port: int) -> None:
        console.say(*console.ready_lines(options, port, access, streams))
        lab_outputs.extend(start_lab_outputs(options, streams))
        console.say(console.RUNNING)

    async def run() -> None:
        cancel_on_stop_signals(asyncio.current_task(), asyncio.get_running_loop())  # (Windows: no add_signal_handler)
        try:
            await serve_streams(streams, options.host, options.port, on_ready=ready, ssl_context=ssl_context,
                                access=access, admission=admission)
        finally:
            for output in lab_outputs:
                output.stop()

    # Python's cyclic GC: with 500 viewers a full collection stalled the loop long enough to lift the
    # p99 latency from ~35 ms to ~100 ms (python -m benchmarks fanout). The objects built so far live
    # as long as the gateway (frozen: never scanned again), and collections come less often.
    gc.freeze()
    gc.set_threshold(50_000, 50, 100)
    try:
        asyncio.run(run())
    except asyncio.CancelledError:
        pass
    except ImuscopeError as exc:  # a feature that could not open once the port was bound (a file, a server)
        return fail(GATEWAY_PROG, exc)
    except OSError as exc:
        return fail(GATEWAY_PROG, RuntimeFailure(f"cannot listen on {options.host}:{options.port}: "
                                                 f"{exc.strerror or exc}"))
    finally:
        for stream in streams:
            stream.source.close()
    console.say(console.stopped(streams))
    return 0


def _tls_context(options, parser):
    """The server's TLS context of --tls-cert/--tls-key (None without); one line if they cannot be loaded."""
    if options.tls is None:
        return None
    import ssl
    cert, key = options.tls
    context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    try:
        context.load_cert_chain(cert, key)
    except (OSError, ssl.SSLError) as exc:
        parser.error(f"--tls-cert/--tls-key: cannot load {cert} / {key}: {exc}")
    return context


def _access(options):
    from ..serve.access import AccessPolicy
    return AccessPolicy(share=options.share, allowed_origins=options.allowed_origins,
                        allowed_hosts=options.allowed_hosts)


def _admission(options):
    from ..serve.admission import VIEWER_CONNECTS_PER_S, Admission, Limits
    per_client = options.per_client
    return Admission(Limits(max_viewers=options.max_viewers, per_client=per_client,
                            per_peer=4 * per_client if per_client else None,
                            trusted_proxies=options.trusted_proxies,
                            viewer_connects_per_s=VIEWER_CONNECTS_PER_S if options.exposed else None))
