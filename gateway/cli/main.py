"""Command line: `python -m gateway [options]` runs the gateway; `python -m gateway filter ...`
runs a filter over a recording. Bad arguments give one line on stderr and exit status 2, a runtime
failure one line and status 1: every failure goes out through `cli_errors` (`Parser.error`, `fail`)."""

from __future__ import annotations

import argparse
import asyncio
import gc
import re
import sys
from pathlib import Path

from .stop_signals import cancel_on_stop_signals
from .. import __version__
from ..filters import DEFAULT_FILTER, FILTERS, make_filter
from .errors import PORT_NUMBER, Parser, fail
from ..errors import ImuscopeError, RuntimeFailure

GATEWAY_PROG = "imuscope"  # the runtime failures' prefix, like the console's lines


def _scenarios_help() -> str:
    """The simulator's scenarios for --help, from its registry (gateway.sources.simulator.SCENARIOS)."""
    import inspect
    from ..sources.simulator import SCENARIOS, Simulator
    default = inspect.signature(Simulator).parameters["scenario"].default
    names = ", ".join(f"{n} (default)" if n == default else n for n in SCENARIOS)
    return f"\n  simulator scenarios (sim:SCENARIO, firmware-sim:SCENARIO): {names}\n"


def gateway_parser() -> Parser:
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
        from ..device.flash import run_flash
        return run_flash(argv[1:])
    return run_gateway(argv)


def run_gateway(argv: list[str]) -> int:
    from ..serve.access import AccessPolicy, is_loopback
    from ..serve.admission import VIEWER_CONNECTS_PER_S, Admission, Limits, parse_networks
    from ..calibration.errors import CalibrationError
    from ..assemble import assemble_stream
    from ..serve.hub import Hub
    from ..calibration.live import LiveCalibration
    from ..serve.server import WEB_ROOT, serve_streams
    from ..sources import SourceError, open_source

    from ..outputs import foxglove_live, mqtt as mqtt_publisher
    from ..outputs.record_files import RawCapture, RecordFile
    from ..outputs.recordings_dir import default_recordings_dir

    parser = gateway_parser()
    args = parser.parse_args(argv)
    mqtt_settings = mqtt_publisher.settings_from_args(args, parser)
    from ..outputs import lsl, osc
    lsl.check_arguments(args, parser)
    osc.check_arguments(args, parser)
    lab_outputs: list = []  # LSL outlets and OSC senders, one per stream
    if args.host is None:
        args.host = "0.0.0.0" if args.share else "127.0.0.1"
    refusal = foxglove_live.check_share(args.foxglove, args.share)
    if refusal is not None:
        parser.error(refusal)
    if args.max_viewers < 1:
        parser.error("--max-viewers must be at least 1")
    if args.max_per_client is not None and args.max_per_client < 1:
        parser.error("--max-per-client must be at least 1")
    try:
        trusted_proxies = parse_networks(args.trusted_proxy)
    except ValueError as exc:
        parser.error(f"--trusted-proxy: {exc}")
    for name in args.allow_host:
        if name != "*" and not re.fullmatch(r"[A-Za-z0-9._-]{1,253}", name):
            parser.error(f"--allow-host {name!r}: give a host name such as imu.example.org (no scheme, no port)")
    ssl_context = None
    if (args.tls_cert is None) != (args.tls_key is None):
        parser.error("--tls-cert and --tls-key go together")
    if args.tls_cert is not None:
        import ssl
        ssl_context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
        try:
            ssl_context.load_cert_chain(args.tls_cert, args.tls_key)
        except (OSError, ssl.SSLError) as exc:
            parser.error(f"--tls-cert/--tls-key: cannot load {args.tls_cert} / {args.tls_key}: {exc}")
    for origin in args.allow_origin:
        if not origin.startswith(("http://", "https://")) or origin.count("/") != 2:
            parser.error(f"--allow-origin {origin!r}: give scheme://host[:port], e.g. https://imu.example.org")
    specs = args.source or ["auto"]
    if len(specs) > 1:
        for option, value in (("--record", args.record), ("--record-raw", args.record_raw),
                              ("--calibration", args.calibration), ("--device", args.device)):
            if value is not None:
                parser.error(f"{option} works with one --source; several were given")
    named = _stream_names(specs, parser)
    # the files are only checked here; they are opened once the port is bound (a gateway that fails on
    # a busy port leaves no file behind to block the retry)
    for option, path in (("--record", args.record), ("--record-raw", args.record_raw)):
        if path is not None and path.exists() and not args.force:
            parser.error(f"{option}: {path}: already exists; not overwriting it (pass --force)")
        if path is not None and not path.parent.is_dir():
            parser.error(f"{option}: {path}: no such directory: {path.parent}")
    recordings_dir = args.recordings_dir or default_recordings_dir()
    if recordings_dir.exists() and not recordings_dir.is_dir():
        parser.error(f"--recordings-dir: {recordings_dir}: not a directory")
    sources = []
    for name, spec in named:
        try:
            source, choice = open_source(spec)
        except SourceError as exc:
            for opened, _ in sources:
                opened.close()
            parser.error(str(exc))
        sources.append((source, choice))
        source.set_euler_order(args.euler_order)  # the sources that decode a sketch's lines
    from ..device.settings import apply_to_sources, wanted_from_args
    wanted = wanted_from_args(args)
    refusal = apply_to_sources(wanted, [s for s, _ in sources]) if wanted is not None else None
    if refusal is not None:
        for opened, _ in sources:
            opened.close()
        parser.error(refusal)
    if args.record_raw is not None and not sources[0][0].byte_stream:
        for opened, _ in sources:
            opened.close()
        parser.error(f"--record-raw needs a byte-stream source (serial, firmware-sim); "
                     f"{specs[0]!r} gave {sources[0][0].kind!r}")
    if not (WEB_ROOT / "node_modules" / "three").is_dir():
        print(f"imuscope: warning: the dashboard's packages are missing: run `npm ci --prefix {WEB_ROOT}` "
              "(make run does it)", flush=True)
    access = AccessPolicy(share=args.share, allowed_origins=tuple(args.allow_origin),
                          allowed_hosts=tuple(args.allow_host))
    exposed = args.share or not (is_loopback(args.host) or args.host == "localhost")
    per_client = args.max_per_client if args.max_per_client is not None else (16 if exposed else None)
    admission = Admission(Limits(max_viewers=args.max_viewers, per_client=per_client,
                                 per_peer=4 * per_client if per_client else None, trusted_proxies=trusted_proxies,
                                 viewer_connects_per_s=VIEWER_CONNECTS_PER_S if exposed else None))
    gateways = []
    own_names = [source.device_name() for source, _ in sources]  # two streams of one kind: named by stream
    for (name, _), (source, choice) in zip(named, sources):
        print(f"imuscope: {choice}" if len(named) == 1 else f"imuscope: stream {name!r}: {choice}", flush=True)
        hub = Hub()
        try:
            device = args.device or default_device(source, name if own_names.count(source.device_name()) > 1 else None)
            calibration = LiveCalibration.load(device, args.calibration, hub.publish, source=source)
        except CalibrationError as exc:
            for opened, _ in sources:
                opened.close()
            parser.error(f"calibration: {exc}")
        print(f"imuscope: {calibration.describe()}", flush=True)
        gateways.append(assemble_stream(source, name=name, filter_name=args.filter, hub=hub,
                                        calibration=calibration, recordings_dir=recordings_dir,
                                        noise_settings=_noise_settings(calibration.device)))
    # the files, the Foxglove server and the broker connections start once the port is bound
    recording = gateways[0].add_feature(RecordFile(gateways[0], args.record, args.force)) if args.record else None
    if args.record_raw is not None:
        gateways[0].add_feature(RawCapture(gateways[0], args.record_raw, args.force))
    foxglove = (gateways[0].add_feature(foxglove_live.FoxgloveOutput(gateways[0], *args.foxglove))
                if args.foxglove is not None else None)
    if mqtt_settings is not None:
        mqtt_publisher.add_publishers(mqtt_settings, gateways)
    if not args.share and not is_loopback(args.host) and args.host != "localhost":
        print(f"imuscope: warning: listening on {args.host} without --share: anyone who reaches this port "
              "controls the gateway", flush=True)

    scheme = "https" if ssl_context else "http"

    def ready(port: int) -> None:
        host = f"[{args.host}]" if ":" in args.host else args.host
        if not args.share:
            print(f"imuscope: dashboard at {scheme}://{host}:{port}/  (WebSocket /ws, health /healthz)", flush=True)
        else:
            from ..serve.host_addresses import link_hosts
            # the bare address opens as "invalid link": said so, the two links that work follow, labelled
            print(f"imuscope: dashboard at {scheme}://{host}:{port}/ needs a token: open the operator one below "
                  "(WebSocket /ws, health /healthz)", flush=True)
            # one link per address of this machine (IP addresses first: other machines may not resolve its name)
            for what, token in (("viewer link (read-only)", access.viewer_token),
                                ("operator link (yours, full control; keep it private; open this one yourself)",
                                 access.operator_token)):
                first, *others = [f"{scheme}://{h}:{port}/?token={token}" for h in link_hosts(args.host)]
                print(f"imuscope: {what}: {first}", flush=True)
                for url in others:
                    print(f"imuscope:   or {url}", flush=True)
        if len(gateways) > 1:
            names = ",".join(g.name for g in gateways)
            page = f"{scheme}://{host}:{port}/side-by-side.html?streams={names}"
            if args.share:  # a link others can open: this machine's address and the viewer token
                from ..serve.host_addresses import link_hosts
                page = (f"{scheme}://{link_hosts(args.host)[0]}:{port}/side-by-side.html?streams={names}"
                        f"&token={access.viewer_token}")
            print(f"imuscope: streams: {names.replace(',', ', ')} (/?stream=NAME); side by side: {page}", flush=True)
        if recording is not None:
            print(f"imuscope: recording to {recording.path}", flush=True)
        if foxglove is not None:
            print(f"imuscope: Foxglove WebSocket at ws://{args.foxglove[0]}:{foxglove.port} (stream "
                  f"{gateways[0].name!r}; no token: this machine only)"
                  + (f", and at {scheme.replace('http', 'ws')}://HOST:{port}/foxglove?token=... with the links' tokens"
                     if args.share else ""), flush=True)
        if mqtt_settings is not None:
            print(f"imuscope: publishing to {mqtt_settings.url} ({', '.join(g.name for g in gateways)})", flush=True)
        if args.lsl:
            outlets = lsl.start_outlets(gateways, args.lsl_orientation_only)  # none (one line) without liblsl
            lab_outputs.extend(outlets)
            if outlets:
                print(f"imuscope: LSL outlets {', '.join(o.outlet_name for o in outlets)}", flush=True)
        if args.osc is not None:
            try:
                lab_outputs.extend(osc.start_outputs(args.osc, args.osc_rate, args.osc_tcp, gateways))
                print(f"imuscope: OSC to {'tcp' if args.osc_tcp else 'udp'}://{args.osc[0]}:{args.osc[1]} at "
                      f"{args.osc_rate:g} Hz (/imuscope/STREAM/...)", flush=True)
            except OSError as exc:
                print(f"imuscope: warning: OSC to {args.osc[0]}:{args.osc[1]}: {exc.strerror or exc}; "
                      "going on without OSC", flush=True)
        print("imuscope: running; Ctrl-C to stop", flush=True)

    async def run() -> None:
        task = asyncio.current_task()
        loop = asyncio.get_running_loop()
        cancel_on_stop_signals(task, loop)  # (Windows' loop has no add_signal_handler)
        try:
            await serve_streams(gateways, args.host, args.port, on_ready=ready, ssl_context=ssl_context,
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
        return fail(GATEWAY_PROG, RuntimeFailure(f"cannot listen on {args.host}:{args.port}: {exc.strerror or exc}"))
    finally:
        for source, _ in sources:
            source.close()
    print(f"imuscope: stopped after {sum(g.pipeline.samples for g in gateways)} samples", flush=True)
    return 0


def _noise_settings(device: str) -> dict | None:
    """The device's `noise --apply` settings, said in one line (a broken file: a warning, none)."""
    from ..calibration import noise_settings
    from ..calibration.errors import CalibrationError
    try:
        settings = noise_settings.load(device)
    except CalibrationError as exc:
        print(f"imuscope: warning: noise settings: {exc}", flush=True)
        return None
    if settings is not None:
        values = ", ".join(f"{k} {v:g}" for k, v in settings["parameters"].items() if isinstance(v, (int, float)))
        print(f"imuscope: noise settings of device {device!r} (noise --apply, from {settings['recording']!r}): "
              f"{values}; the filters keep their own parameters", flush=True)
    return settings


def _stream_names(specs: list[str], parser) -> list[tuple[str, str]]:
    """[(name, spec)]: `NAME=SPEC` names a stream; otherwise one source is "main" and several are
    named after their kinds (sim, serial, sim-2...)."""
    import re

    from ..sources import kind_of
    named, seen = [], set()
    for spec in specs:
        m = re.fullmatch(r"([A-Za-z][A-Za-z0-9_-]{0,31})=(.+)", spec)
        name, spec = (m.group(1), m.group(2)) if m else (None, spec)
        if name is None:
            base = "main" if len(specs) == 1 else kind_of(spec) or "stream"
            name, n = base, 2
            while name in seen:
                name, n = f"{base}-{n}", n + 1
        elif name in seen:
            parser.error(f"--source {name}=...: the name {name!r} is used twice")
        seen.add(name)
        named.append((name, spec))
    return named


def default_device(source, stream: str | None = None) -> str:
    """The calibration device name a source implies: the one the source names (`Source.device_name`:
    `sim-rest`, `firmware-sim-motion`, a port's name), or the stream's name when given (several streams
    whose sources name the same device must not share one file)."""
    return stream if stream is not None else source.device_name()
