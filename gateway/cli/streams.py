"""The gateway's streams opened from the checked options (gateway/cli/options.py): the sources,
the board settings asked for, each device's calibration, each stream put together
(gateway/assemble.py) with the outputs the options ask for (opened once the port is bound).

One clean-up path: whatever fails while opening, every source opened so far is closed and the
failure goes on as one UsageError line.
"""

from __future__ import annotations

from ..assemble import assemble_stream
from ..errors import UsageError
from ..stream import Stream
from . import console
from .options import GatewayOptions


def open_streams(options: GatewayOptions, web_root) -> list[Stream]:
    from ..device.settings import apply_to_sources
    from ..sources import open_source
    opened: list = []
    try:
        chosen = []
        for _, spec in options.streams:
            source, choice = open_source(spec)  # SourceError: a UsageError
            opened.append(source)
            chosen.append(choice)
            source.set_euler_order(options.euler_order)  # the sources that decode a sketch's lines
        if options.board is not None:
            refusal = apply_to_sources(options.board, opened)
            if refusal is not None:
                raise UsageError(refusal)
        if options.record_raw is not None and not opened[0].byte_stream:
            raise UsageError(f"--record-raw needs a byte-stream source (serial, firmware-sim); "
                             f"{options.streams[0][1]!r} gave {opened[0].kind!r}")
        if not (web_root / "node_modules" / "three").is_dir():
            console.say(console.missing_packages(web_root))
        own_names = [source.device_name() for source in opened]  # two streams of one kind: named by stream
        streams = []
        for (name, _), source, choice in zip(options.streams, opened, chosen):
            console.say(console.source_chosen(name, choice, options.several))
            stream_device = name if own_names.count(source.device_name()) > 1 else None
            streams.append(_assemble(options, name, source, stream_device))
        add_outputs(options, streams)
        return streams
    except BaseException:
        for source in opened:
            source.close()
        raise


def _assemble(options: GatewayOptions, name: str, source, stream_device: str | None) -> Stream:
    from ..calibration.errors import CalibrationError
    from ..calibration.live import LiveCalibration
    from ..serve.hub import Hub
    hub = Hub()
    try:
        device = options.device or default_device(source, stream_device)
        calibration = LiveCalibration.load(device, options.calibration, hub.publish, source=source)
    except CalibrationError as exc:
        raise UsageError(f"calibration: {exc}") from None
    console.say(calibration.describe())
    calibration.say = console.say  # (later lines: a board whose sensors are not the calibration's)
    return assemble_stream(source, name=name, filter_name=options.filter, hub=hub, calibration=calibration,
                           recordings_dir=options.recordings_dir,
                           noise_settings=noise_settings(calibration.device) if options.noise_settings else None)


def add_outputs(options: GatewayOptions, streams: list[Stream]) -> None:
    """The outputs the options ask for, as features: the files, the Foxglove server and the broker
    connections open once the port is bound."""
    from ..outputs import foxglove_live, mqtt
    from ..outputs.record_files import RawCapture, RecordFile
    first = streams[0]
    if options.record is not None:
        first.add_feature(RecordFile(first, options.record, options.force))
    if options.record_raw is not None:
        first.add_feature(RawCapture(first, options.record_raw, options.force))
    if options.foxglove is not None:
        first.add_feature(foxglove_live.FoxgloveOutput(first, *options.foxglove))
    if options.mqtt is not None:
        mqtt.add_publishers(options.mqtt, streams)


def start_lab_outputs(options: GatewayOptions, streams: list[Stream]) -> list:
    """Once the port is bound: the LSL outlets and OSC senders asked for, each plugged into its
    stream; one that cannot start is one warning line, and the gateway goes on without it."""
    from ..outputs import lsl, osc
    started: list = []
    if options.lsl:
        outlets = lsl.start_outlets(streams, options.lsl_orientation_only)  # none (one line) without liblsl
        started.extend(outlets)
        if outlets:
            console.say(console.lsl_outlets(outlets))
    if options.osc is not None:
        try:
            started.extend(osc.start_outputs(options.osc, options.osc_rate_hz, options.osc_tcp, streams))
            console.say(console.osc_sending(options))
        except OSError as exc:
            console.say(console.osc_failed(options, exc))
    return started


def default_device(source, stream: str | None = None) -> str:
    """The calibration device name a source implies: the one the source names (`Source.device_name`:
    `sim-rest`, `firmware-sim-motion`, a port's name), or the stream's name when given (several streams
    whose sources name the same device must not share one file)."""
    return stream if stream is not None else source.device_name()


def noise_settings(device: str) -> dict | None:
    """The device's `noise --apply` settings, said in one line (a broken file or a value no filter
    may take: a warning, none: the filters keep their defaults)."""
    from ..calibration import noise_settings as store
    from ..calibration.errors import CalibrationError
    try:
        settings = store.load(device)
    except CalibrationError as exc:
        console.say(f"warning: noise settings: {exc}; the filters keep their defaults")
        return None
    if settings is not None:
        console.say(console.noise_settings_of(device, settings))
    return settings


__all__ = ["add_outputs", "default_device", "noise_settings", "open_streams", "start_lab_outputs"]
