"""What the gateway prints for the person at the console, every line in one place (but the
calibration's own `LiveCalibration.describe()`): what each stream's source is, the warnings, the links once the port is bound (the
dashboard, share links, side by side, the outputs), how to stop it and what it did.

Each function returns the lines; `say` prints them (flushed: a supervisor reads them as they come).
"""

from __future__ import annotations

from pathlib import Path

from .options import GatewayOptions

PREFIX = "imuscope: "


def say(*lines: str) -> None:
    for line in lines:
        print(f"{PREFIX}{line}", flush=True)


def missing_packages(web_root: Path) -> str:
    return (f"warning: the dashboard's packages are missing: run `npm ci --prefix {web_root}` "
            "(make run does it)")


def source_chosen(name: str, choice: str, several: bool) -> str:
    return f"stream {name!r}: {choice}" if several else choice


def noise_settings_of(device: str, settings: dict) -> str:
    from ..calibration.noise_settings import applied
    values = ", ".join(f"{k} {v:g}" for k, v in applied(settings).items())
    return (f"noise settings of device {device!r} (noise --apply, from {settings.get('recording')!r}): "
            f"the filters take {values or 'nothing'} (--no-noise-settings: the defaults)")


def exposed_without_share(host: str) -> str:
    return (f"warning: listening on {host} without --share: anyone who reaches this port "
            "controls the gateway")


def ready_lines(options: GatewayOptions, port: int, access, streams) -> list[str]:
    """Once the port is bound: where the dashboard is, the links to share, the streams side by
    side, and the outputs running."""
    from ..serve.host_addresses import link_hosts
    scheme = options.scheme
    host = f"[{options.host}]" if ":" in options.host else options.host
    if not options.share:
        lines = [f"dashboard at {scheme}://{host}:{port}/  (WebSocket /ws, health /healthz)"]
    else:
        # the bare address opens as "invalid link": said so, the two links that work follow, labelled
        lines = [f"dashboard at {scheme}://{host}:{port}/ needs a token: open the operator one below "
                 "(WebSocket /ws, health /healthz)"]
        # one link per address of this machine (IP addresses first: other machines may not resolve its name)
        for what, token in (("viewer link (read-only)", access.viewer_token),
                            ("operator link (yours, full control; keep it private; open this one yourself)",
                             access.operator_token)):
            first, *others = [f"{scheme}://{h}:{port}/?token={token}" for h in link_hosts(options.host)]
            lines.append(f"{what}: {first}")
            lines += [f"  or {url}" for url in others]
    if len(streams) > 1:
        names = ",".join(s.name for s in streams)
        page = f"{scheme}://{host}:{port}/side-by-side.html?streams={names}"
        if options.share:  # a link others can open: this machine's address and the viewer token
            page = (f"{scheme}://{link_hosts(options.host)[0]}:{port}/side-by-side.html?streams={names}"
                    f"&token={access.viewer_token}")
        lines.append(f"streams: {names.replace(',', ', ')} (/?stream=NAME); side by side: {page}")
    recording = streams[0].feature("record_file")
    if recording is not None:
        lines.append(f"recording to {recording.path}")
    foxglove = streams[0].feature("foxglove")
    if foxglove is not None:
        lines.append(f"Foxglove WebSocket at ws://{options.foxglove[0]}:{foxglove.port} (stream "
                     f"{streams[0].name!r}; no token: this machine only)"
                     + (f", and at {scheme.replace('http', 'ws')}://HOST:{port}/foxglove?token=... with the links' "
                        "tokens" if options.share else ""))
    if options.mqtt is not None:
        lines.append(f"publishing to {options.mqtt.url} ({', '.join(s.name for s in streams)})")
    return lines


def lsl_outlets(outlets) -> str:
    return f"LSL outlets {', '.join(o.outlet_name for o in outlets)}"


def osc_sending(options: GatewayOptions) -> str:
    host, port = options.osc
    return (f"OSC to {'tcp' if options.osc_tcp else 'udp'}://{host}:{port} at {options.osc_rate_hz:g} Hz "
            "(/imuscope/STREAM/...)")


def osc_failed(options: GatewayOptions, exc: OSError) -> str:
    host, port = options.osc
    return f"warning: OSC to {host}:{port}: {exc.strerror or exc}; going on without OSC"


RUNNING = "running; Ctrl-C to stop"


def stopped(streams) -> str:
    return f"stopped after {sum(s.pipeline.samples for s in streams)} samples"


__all__ = ["RUNNING", "exposed_without_share", "lsl_outlets", "missing_packages", "noise_settings_of",
           "osc_failed", "osc_sending", "ready_lines", "say", "source_chosen", "stopped"]
