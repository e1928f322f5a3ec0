"""Sources by --source SPEC:

    auto                          a connected Arduino if one is found, else the simulator
    sim[:SCENARIO][@RATE_HZ]      the built-in simulator (scenarios: see gateway.sources.simulator.SCENARIOS)
    serial:PATH_OR_URL[@BAUD]     a serial port or pyserial URL (default 115200 baud)
    replay:FILE[@SPEED]           a recording CSV, at SPEED times its recorded pace (default 1)
    raw:FILE[@SPEED]              a raw serial capture (--record-raw) through the decoder
    ws://HOST:PORT/ws?token=...   another gateway's stream (a relay: outbound, works from behind NAT)
    firmware-sim[:SCENARIO[,OPT...]][@BAUD]
                                  the real firmware on a simulated UNO (simavr) fed by the simulator;
                                  OPT: legacy, no-accel, no-gyro, no-mag, accel-late=S, gyro-late=S,
                                  mag-late=S, fast, l3gd20; BAUD 115200 or 1000000
"""

from __future__ import annotations

from .base import Source, SourceError, SourceEvent, SourceFormat, SourceStatus
from .firmware_sim import FirmwareSimSource
from .raw_replay import RawReplaySource
from .relay import RelaySource
from .replay import ReplaySource
from .serial_port import DEFAULT_BAUD, SerialSource
from .simulated import SimulatorSource

SPEC_HELP = __doc__
RELAY_SCHEMES = ("ws", "wss")  # a relay's spec is its URL


def kind_of(spec: str) -> str:
    """The kind a SPEC names (`sim`, `serial`, ..., `relay` for a ws:// or wss:// URL), as the
    registry keys it; a stream without a name of its own is named after it."""
    kind = spec.split(":", 1)[0].split("@", 1)[0]
    return "relay" if kind in RELAY_SCHEMES else kind


# {kind: its class}: the one table of source kinds; each class parses its own spec (`from_spec`)
REGISTRY: dict[str, type[Source]] = {
    "sim": SimulatorSource,
    "serial": SerialSource,
    "replay": ReplaySource,
    "raw": RawReplaySource,
    "firmware-sim": FirmwareSimSource,
    "relay": RelaySource,
}


def open_source(spec: str) -> tuple[Source, str]:
    """The source for a SPEC, and a sentence saying what was chosen (for the console).

    Raises SourceError with a one-line message for a spec that is malformed or cannot be opened.
    """
    kind = kind_of(spec)
    rest = spec if kind == "relay" else spec[len(kind):].removeprefix(":")
    if kind == "auto" and not rest:
        return _auto()
    source_class = REGISTRY.get(kind)
    if source_class is None:
        raise SourceError(f"--source {spec!r}: unknown source; use auto, sim[:SCENARIO][@RATE_HZ], "
                          "serial:PATH[@BAUD], replay:FILE[@SPEED], raw:FILE[@SPEED], firmware-sim or "
                          "ws://HOST:PORT/ws")
    src = source_class.from_spec(rest, spec)
    if kind == "relay":
        return src, f"source {src.spec}: {src.description} (token not shown)"
    return src, f"source {spec}: {src.description}"


def _auto() -> tuple[Source, str]:
    from .autodetect import find_boards
    boards = find_boards()
    for path, label in boards:
        try:
            src = SerialSource(path, DEFAULT_BAUD, spec=f"serial:{path}@{DEFAULT_BAUD}",
                               description=f"{label} at {DEFAULT_BAUD} baud")
        except SourceError as exc:
            print(f"imuscope: found {label} but could not open it: {exc}")
            continue
        return src, f"source auto: found {label}: using {src.spec}"
    src = SimulatorSource(spec="sim:motion@100")
    return src, f"source auto: no board found, using the built-in simulator ({src.description})"


__all__ = ["Source", "SourceError", "SourceEvent", "SourceFormat", "SourceStatus", "REGISTRY", "kind_of", "open_source",
           "SPEC_HELP"]
