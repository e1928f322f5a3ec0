"""Sources by --source SPEC:

    auto                          a connected Arduino if one is found, else the simulator
    sim[:SCENARIO][@RATE_HZ]      the built-in simulator (scenarios: see gateway.simulator.SCENARIOS)
    serial:PATH_OR_URL[@BAUD]     a serial port or pyserial URL (default 115200 baud)
    replay:FILE[@SPEED]           a recording CSV, at SPEED times its recorded pace (default 1)
    raw:FILE[@SPEED]              a raw serial capture (--record-raw) through the decoder
    ws://HOST:PORT/ws?token=...   another gateway's stream (a relay: outbound, works from behind NAT)
    firmware-sim[:SCENARIO[,OPT...]][@BAUD]
                                  the real firmware on a simulated UNO (simavr) fed by the simulator;
                                  OPT: legacy, no-accel, no-gyro, no-mag, fast; BAUD 115200 or 1000000
"""

from __future__ import annotations

from .base import Source, SourceError, SourceEvent, SourceStatus

DEFAULT_BAUD = 115200
SPEC_HELP = __doc__


def _split_at(text: str) -> tuple[str, str | None]:
    head, sep, tail = text.rpartition("@")
    return (head, tail) if sep else (text, None)


def _number(text: str, what: str, spec: str, kind=float):
    try:
        value = kind(text)
    except ValueError:
        raise SourceError(f"--source {spec!r}: {what} must be a number, got {text!r}") from None
    if not value > 0:
        raise SourceError(f"--source {spec!r}: {what} must be > 0, got {text!r}")
    return value


def _baud(text: str, spec: str) -> int:
    """The BAUD of a spec: decimal digits only, from 1 to the most pyserial can set (MAX_BAUD)."""
    from .serial_port import MAX_BAUD
    if not (text.isascii() and text.isdigit() and len(text) <= len(str(MAX_BAUD))
            and 1 <= int(text) <= MAX_BAUD):
        raise SourceError(f"--source {spec[:80]!r}: BAUD must be a number from 1 to {MAX_BAUD} "
                          f"(whole baud), got {text[:20]!r}")
    return int(text)


def _file_and_speed(rest: str, spec: str, example: str) -> tuple[str, float]:
    """FILE[@SPEED] of a playback spec (speed 1 by default)."""
    path, speed = _split_at(rest)
    if not path:
        raise SourceError(f"--source {spec!r}: give a file, e.g. {example}")
    return path, _number(speed, "SPEED", spec) if speed is not None else 1.0


def open_source(spec: str, raw_capture=None) -> tuple[Source, str]:
    """The source for a SPEC, and a sentence saying what was chosen (for the console).

    Raises SourceError with a one-line message for a spec that is malformed or cannot be opened.
    """
    kind = spec.split(":", 1)[0].split("@", 1)[0]
    rest = spec[len(kind):].removeprefix(":")
    if kind == "auto" and not rest:
        return _auto(raw_capture)
    if kind == "sim":
        from ..simulator import SCENARIOS
        from .simulated import SimulatorSource
        scenario, rate = _split_at(rest)
        scenario = scenario or "motion"
        if scenario not in SCENARIOS:
            raise SourceError(f"--source {spec!r}: unknown scenario {scenario!r}; "
                              f"choose one of: {', '.join(SCENARIOS)}")
        rate_hz = _number(rate, "RATE_HZ", spec) if rate is not None else 100.0
        if rate_hz > 2000:
            raise SourceError(f"--source {spec!r}: RATE_HZ above 2000 is not supported")
        src = SimulatorSource(scenario, rate_hz, spec=spec)
        return src, f"source {spec}: {src.description}"
    if kind == "serial":
        from .serial_port import SerialSource
        path, baud = _split_at(rest)
        if not path:
            raise SourceError(f"--source {spec!r}: give a port, e.g. serial:/dev/ttyACM0@115200")
        baud_rate = _baud(baud, spec) if baud is not None else DEFAULT_BAUD
        src = SerialSource(path, baud_rate, spec=spec, raw_capture=raw_capture)
        return src, f"source {spec}: {src.description}"
    if kind == "replay":
        from .replay import ReplaySource
        src = ReplaySource(*_file_and_speed(rest, spec, "replay:session.csv@2"), spec=spec)
        return src, f"source {spec}: {src.description}"
    if kind == "firmware-sim":
        from .firmware_sim import FirmwareSimSource
        body, baud = _split_at(rest)
        scenario, *options = (body or "motion").split(",")
        baud_rate = _baud(baud, spec) if baud is not None else DEFAULT_BAUD
        src = FirmwareSimSource(scenario or "motion", tuple(options), baud_rate, spec=spec)
        return src, f"source {spec}: {src.description}"
    if kind in ("ws", "wss"):
        from .relay import RelaySource
        src = RelaySource(spec)
        return src, f"source {src.spec}: {src.description} (token not shown)"
    if kind == "raw":
        from .raw_replay import RawReplaySource
        src = RawReplaySource(*_file_and_speed(rest, spec, "raw:capture.bin"), spec=spec)
        return src, f"source {spec}: {src.description}"
    raise SourceError(f"--source {spec!r}: unknown source; use auto, sim[:SCENARIO][@RATE_HZ], "
                      "serial:PATH[@BAUD], replay:FILE[@SPEED], raw:FILE[@SPEED] or firmware-sim")


def _auto(raw_capture=None) -> tuple[Source, str]:
    from .autodetect import find_boards
    from .serial_port import SerialSource
    from .simulated import SimulatorSource
    boards = find_boards()
    for path, label in boards:
        try:
            src = SerialSource(path, DEFAULT_BAUD, spec=f"serial:{path}@{DEFAULT_BAUD}",
                               description=f"{label} at {DEFAULT_BAUD} baud", raw_capture=raw_capture)
        except SourceError as exc:
            print(f"imuscope: found {label} but could not open it: {exc}")
            continue
        return src, f"source auto: found {label}: using {src.spec}"
    src = SimulatorSource(spec="sim:motion@100")
    return src, f"source auto: no board found, using the built-in simulator ({src.description})"


__all__ = ["Source", "SourceError", "SourceEvent", "SourceStatus", "open_source", "SPEC_HELP"]
