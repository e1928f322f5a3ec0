"""The gateway's command line checked into one value: `gateway_options(parser, argv)` parses the
arguments and checks every one that can be checked before anything is opened, giving a
`GatewayOptions`. A bad argument is `parser.error` (one line, exit status 2). Nothing here opens a
source, a port or a file (it only looks whether files and directories are there).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from ..outputs.mqtt import MqttSettings

DEFAULT_PER_CLIENT = 16  # connections one client address may hold once the port is exposed


@dataclass(frozen=True)
class GatewayOptions:
    streams: tuple[tuple[str, str], ...]  # (name, source spec) in the order given
    host: str
    port: int
    share: bool
    filter: str
    euler_order: str
    record: Path | None
    record_raw: Path | None
    force: bool
    recordings_dir: Path
    allowed_origins: tuple[str, ...]
    allowed_hosts: tuple[str, ...]
    max_viewers: int
    per_client: int | None  # None: no cap
    trusted_proxies: tuple
    tls: tuple[Path, Path] | None  # (certificate chain, key)
    device: str | None
    calibration: Path | None
    noise_settings: bool  # False: --no-noise-settings (the filters keep their defaults)
    board: object | None  # device.settings.Wanted: the board's rate and full scales asked for
    mqtt: MqttSettings | None
    foxglove: tuple[str, int] | None
    lsl: bool
    lsl_orientation_only: bool
    osc: tuple[str, int] | None
    osc_rate_hz: float
    osc_tcp: bool

    @property
    def several(self) -> bool:
        return len(self.streams) > 1

    @property
    def exposed(self) -> bool:
        """Reachable from other machines: shared, or listening beyond loopback."""
        return self.share or not _loopback(self.host)

    @property
    def scheme(self) -> str:
        return "https" if self.tls is not None else "http"


def _loopback(host: str) -> bool:
    from ..serve.access import is_loopback
    return is_loopback(host) or host == "localhost"


def gateway_options(parser, argv: list[str], environ: dict[str, str] | None = None) -> GatewayOptions:
    """The checked options of `python -m gateway ARGS` (`parser`: `gateway_parser()`; `environ`: the
    MQTT credentials' environment, default os.environ)."""
    from ..device.settings import wanted_from_args
    from ..outputs import foxglove_live, lsl, mqtt, osc
    from ..outputs.recordings_dir import default_recordings_dir
    from ..serve.admission import parse_networks

    args = parser.parse_args(argv)
    mqtt_settings = mqtt.settings_from_args(args, parser, environ)
    lsl.check_arguments(args, parser)
    osc.check_arguments(args, parser)
    host = args.host if args.host is not None else ("0.0.0.0" if args.share else "127.0.0.1")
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
    if (args.tls_cert is None) != (args.tls_key is None):
        parser.error("--tls-cert and --tls-key go together")
    for origin in args.allow_origin:
        if not origin.startswith(("http://", "https://")) or origin.count("/") != 2:
            parser.error(f"--allow-origin {origin!r}: give scheme://host[:port], e.g. https://imu.example.org")
    specs = args.source or ["auto"]
    if len(specs) > 1:
        for option, value in (("--record", args.record), ("--record-raw", args.record_raw),
                              ("--calibration", args.calibration), ("--device", args.device)):
            if value is not None:
                parser.error(f"{option} works with one --source; several were given")
    streams = stream_names(specs, parser)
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
    exposed = args.share or not _loopback(host)
    per_client = args.max_per_client if args.max_per_client is not None else (DEFAULT_PER_CLIENT if exposed else None)
    return GatewayOptions(
        streams=tuple(streams), host=host, port=args.port, share=args.share, filter=args.filter,
        euler_order=args.euler_order, record=args.record, record_raw=args.record_raw, force=args.force,
        recordings_dir=recordings_dir, allowed_origins=tuple(args.allow_origin),
        allowed_hosts=tuple(args.allow_host), max_viewers=args.max_viewers, per_client=per_client,
        trusted_proxies=tuple(trusted_proxies),
        tls=None if args.tls_cert is None else (args.tls_cert, args.tls_key), device=args.device,
        calibration=args.calibration, noise_settings=not args.no_noise_settings, board=wanted_from_args(args), mqtt=mqtt_settings, foxglove=args.foxglove,
        lsl=args.lsl, lsl_orientation_only=args.lsl_orientation_only, osc=args.osc, osc_rate_hz=args.osc_rate,
        osc_tcp=args.osc_tcp)


def stream_names(specs: list[str], parser) -> list[tuple[str, str]]:
    """[(name, spec)]: `NAME=SPEC` names a stream; otherwise one source is "main" and several are
    named after their kinds (sim, serial, sim-2...)."""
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


__all__ = ["GatewayOptions", "gateway_options", "stream_names"]
