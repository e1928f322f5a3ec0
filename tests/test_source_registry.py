"""The source registry: one table of kinds, each spec parsed by its kind, a relay named `relay`."""

from __future__ import annotations

import argparse
from pathlib import Path
from types import SimpleNamespace

import pytest

from gateway.cli.options import stream_names as _stream_names
from gateway.cli.streams import default_device
from gateway.errors import UsageError
from gateway.sources import REGISTRY, Source, SourceError, kind_of, open_source
from gateway.sources.firmware_sim import FirmwareSimSource
from gateway.sources.raw_replay import RawReplaySource
from gateway.sources.serial_port import SerialSource
from gateway.sources.relay import RelaySource
from gateway.sources.replay import ReplaySource
from gateway.sources.simulated import SimulatorSource

from gateway_harness import events_until


def test_every_kind_of_the_help_is_in_the_one_table():
    assert set(REGISTRY) == {"sim", "serial", "replay", "raw", "firmware-sim", "relay"}
    for kind, source_class in REGISTRY.items():  # {kind: SourceClass}, each parsing its own spec
        assert issubclass(source_class, Source) and source_class.kind == kind
        assert source_class.from_spec.__func__ is not Source.from_spec.__func__


@pytest.mark.parametrize("spec, kind", [("sim", "sim"), ("sim@400", "sim"), ("sim:bumps@200", "sim"),
                                        ("serial:/dev/ttyACM0@115200", "serial"), ("replay:a.csv@2", "replay"),
                                        ("raw:cap.bin", "raw"), ("firmware-sim:rest,legacy", "firmware-sim"),
                                        ("ws://h:8080/ws?token=t", "relay"), ("wss://h/ws", "relay")])
def test_the_kind_of_a_spec(spec, kind):
    assert kind_of(spec) == kind


def test_each_class_parses_its_own_spec(tmp_path):
    sim = SimulatorSource.from_spec("bumps@200", "sim:bumps@200")
    assert (sim.rate_hz, sim.spec) == (200.0, "sim:bumps@200")
    recording = tmp_path / "run.csv"
    recording.write_text("t,ax,ay,az,gx,gy,gz,mx,my,mz\n0,0,0,9.81,0,0,0,,,\n0.01,0,0,9.81,0,0,0,,,\n")
    replay = ReplaySource.from_spec(f"{recording}@2", f"replay:{recording}@2")
    assert replay.speed == 2.0 and replay.path == recording
    relay = RelaySource.from_spec("ws://127.0.0.1:9/ws?token=t", "ws://127.0.0.1:9/ws?token=t")
    assert relay.kind == "relay" and "token" not in relay.spec
    serial = SerialSource.from_spec("loop://@9600", "serial:loop://@9600")
    assert (serial.url, serial.baud, serial.spec) == ("loop://", 9600, "serial:loop://@9600")
    assert SerialSource.from_spec("loop://", "serial:loop://").baud == 115200
    serial.close()
    capture = tmp_path / "cap.bin"
    capture.write_bytes(b"# a comment\n0.0,0,0,9.81,0,0,0\n0.01,0,0,9.81,0,0,0\n")
    raw = RawReplaySource.from_spec(f"{capture}@4", f"raw:{capture}@4")
    assert (raw.path, raw.speed, raw.spec) == (capture, 4.0, f"raw:{capture}@4")


@pytest.mark.parametrize("spec, words", [("firmware-sim:spin", "unknown scenario"),
                                         ("firmware-sim:rest,wobbly", "unknown option"),
                                         ("firmware-sim:rest@9600", "baud must be one of"),
                                         ("firmware-sim:rest@fast", "BAUD must be a number"),
                                         ("firmware-sim:rest,gyro-late=x", "seconds > 0"),
                                         ("raw:", "give a file"), ("raw:/nonexistent.bin", "no such file"),
                                         ("serial:loop://@0", "BAUD must be a number")])
def test_the_byte_stream_kinds_refuse_a_bad_spec_in_their_own_from_spec(spec, words):
    with pytest.raises(SourceError, match=words):  # (firmware-sim refuses before building or starting anything)
        open_source(spec)


def test_each_source_names_its_calibration_device(pty_port):
    _, path = pty_port
    serial = SerialSource.from_spec(path, f"serial:{path}")
    try:
        assert default_device(serial) == serial.device_name() == Path(path).name
        assert default_device(serial, "desk") == "desk"  # several streams: the stream's name
    finally:
        serial.close()
    # each simulator scenario is a device of its own, the firmware in the simulator another
    assert default_device(SimulatorSource.from_spec("", "sim")) == "sim-motion"
    assert default_device(SimulatorSource.from_spec("calibrate", "sim:calibrate")) == "sim-calibrate"
    fw = SimpleNamespace(kind="firmware-sim", scenario="rest")
    assert FirmwareSimSource.device_name(fw) == "firmware-sim-rest"  # not its pty


@pytest.mark.parametrize("spec, words", [("sim:nope", "unknown scenario"), ("sim@0", "must be > 0"),
                                         ("sim@5000", "above 2000"), ("replay:", "give a file"),
                                         ("serial:", "give a port"), ("bogus:x", "unknown source"),
                                         ("ws://", "give ws://")])
def test_a_bad_spec_is_one_usage_error_line(spec, words):
    with pytest.raises(SourceError) as caught:
        open_source(spec)
    assert words in str(caught.value) and "\n" not in str(caught.value)
    assert isinstance(caught.value, UsageError)


def test_a_relay_stream_is_named_relay_like_its_kind():
    parser = argparse.ArgumentParser()
    names = _stream_names(["ws://h:1/ws?token=t", "sim", "wss://g/ws"], parser)
    assert [n for n, _ in names] == ["relay", "sim", "relay-2"]


async def test_a_serial_source_announces_its_format_itself_before_the_first_sample_of_it(pty_port):
    import os

    from gateway.sample import ImuSample
    from gateway.sources import SourceFormat, SourceStatus

    master, path = pty_port
    source = SerialSource(path, 115200)
    assert source.sends_fused_quaternions is None  # a byte stream: not known before its first bytes
    os.write(master, b"boot noise\r\n" + b"1.00 0.00 0.00 0.00\r\n" * 3)  # the thesis firmware's fused lines
    try:
        events = await events_until(source, lambda got: sum(isinstance(e, ImuSample) for e in got) == 3, timeout=5)
    finally:
        source.close()
    assert [type(e).__name__ for e in events] == ["SourceStatus", "SourceFormat"] + ["ImuSample"] * 3
    assert isinstance(events[0], SourceStatus) and events[1] == SourceFormat(True)


def test_sources_declare_what_they_can_do_instead_of_being_probed(tmp_path):
    """Capabilities live on `Source` with the defaults of a source that cannot: a byte stream
    (--record-raw, --euler-order), a board to configure, a simulated scenario (calibration steps)."""
    assert (Source.byte_stream, Source.device_link, Source.simulated_scenario) == (False, None, None)
    sim = SimulatorSource("rest", 50.0)
    assert sim.simulated_scenario == "rest" and not sim.byte_stream and sim.device_link is None
    assert sim.detected_format is None and sim.device_info() is None
    sim.set_euler_order("zyx")  # nothing to set: no sketch lines
    (tmp_path / "r.csv").write_text("t,ax,ay,az,gx,gy,gz,mx,my,mz\n0,0,0,9.8,0,0,0,20,0,-40\n")
    replay = ReplaySource(str(tmp_path / "r.csv"))
    assert replay.simulated_scenario is None and not replay.byte_stream and replay.device_link is None
    assert SerialSource.byte_stream and FirmwareSimSource.byte_stream  # a serial port opens when made
