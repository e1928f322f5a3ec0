"""The feature interface (gateway/stream_feature.py) and where a stream is put together
(gateway/assemble.py): what a feature declares reaches the stream's controls, source swaps,
hello, health, link counters and its open/close, and nothing else is set on the stream."""

from __future__ import annotations

import asyncio
import json

import pytest
from websockets.asyncio.client import connect

from conftest import timeout_s
from gateway.assemble import assemble_stream
from gateway.serve import wire
from gateway.sources.simulated import SimulatorSource
from gateway.stream_feature import StreamFeature
from gateway_harness import ask, running_gateway


class Probe(StreamFeature):
    """A feature that declares everything and writes down what it is told."""

    name = "probe"

    def __init__(self, stream, fail_open: Exception | None = None) -> None:
        self.stream, self.fail_open = stream, fail_open
        self.events: list[str] = []
        self.replaced: list = []

    def controls(self):
        return {"probe": lambda request: wire.ack("probe", seen=request.get("n"))}

    def source_replaced(self, source) -> None:
        self.replaced.append((source, self.stream.source))  # told first: the old source is still there

    def hello(self):
        return {"probe_hello": 1}

    def health(self):
        return {"probe_health": {"open": "open" in self.events}}

    def link_stats(self):
        return {"probe_link": 7}

    def open(self) -> None:
        if self.fail_open is not None:
            raise self.fail_open
        self.events.append("open")

    def close(self) -> None:
        self.events.append("close")


class Other(Probe):
    name = "other"


def test_the_defaults_add_nothing_and_do_nothing():
    feature = StreamFeature()
    assert (feature.controls(), feature.hello(), feature.health(), feature.link_stats()) == ({}, {}, {}, {})
    assert feature.greeting() == []
    assert feature.source_replaced(None) is None and feature.open() is None and feature.close() is None


def test_an_assembled_stream_has_the_features_every_served_stream_has():
    stream = assemble_stream(SimulatorSource("rest", 50.0))
    assert list(stream.features) == ["calibration", "noise_settings", "replay_control", "markers", "device"]
    assert list(stream.controls) == ["tare", "untare", "set_filter", "compare", "calibrate", "noise_settings", "replay_control",
                                    "marker", "device"]
    with_recordings = assemble_stream(SimulatorSource("rest", 50.0), recordings_dir="unused-until-a-recording")
    assert list(with_recordings.features)[-1] == "recordings"
    assert {"record", "replay", "live"} <= set(with_recordings.controls)


def test_without_calibration_the_calibrate_control_says_so():
    stream = assemble_stream(SimulatorSource("rest", 50.0))
    reply = stream.controls["calibrate"]({"type": "calibrate", "action": "status"})
    assert reply == wire.error("calibration", "this gateway runs without calibration")


def test_a_features_hello_health_and_link_additions_reach_the_stream():
    stream = assemble_stream(SimulatorSource("rest", 50.0))
    assert "probe_hello" not in stream.hello() and stream.health()["mqtt"] is None
    probe = stream.add_feature(Probe(stream))
    assert stream.feature("probe") is probe
    assert stream.hello()["probe_hello"] == 1
    health = stream.health()
    assert health["probe_health"] == {"open": False} and health["link"]["probe_link"] == 7
    assert stream.stats_message()["link"]["probe_link"] == 7


def test_two_features_may_not_share_a_name_or_a_control():
    stream = assemble_stream(SimulatorSource("rest", 50.0))
    stream.add_feature(Probe(stream))
    with pytest.raises(ValueError, match="name"):
        stream.add_feature(Probe(stream))
    with pytest.raises(ValueError, match="'probe'"):
        stream.add_feature(Other(stream))  # same control type, other name
    assert "other" not in stream.features


def test_a_removed_feature_takes_its_controls_with_it():
    stream = assemble_stream(SimulatorSource("rest", 50.0))
    probe = stream.add_feature(Probe(stream))
    stream.remove_feature(probe)
    assert "probe" not in stream.controls and stream.feature("probe") is None
    stream.remove_feature(probe)  # again: nothing
    stream.add_feature(Other(stream))  # its control type is free again


def test_open_runs_in_order_and_close_in_reverse_only_for_those_opened():
    stream = assemble_stream(SimulatorSource("rest", 50.0))
    log: list[str] = []

    class Step(StreamFeature):
        def __init__(self, name, fail=False):
            self.name, self.fail = name, fail

        def open(self):
            if self.fail:
                raise RuntimeError(f"{self.name} cannot open")
            log.append(f"open {self.name}")

        def close(self):
            log.append(f"close {self.name}")

    for step in (Step("a"), Step("b"), Step("c", fail=True), Step("d")):
        stream.add_feature(step)
    with pytest.raises(RuntimeError, match="c cannot open"):
        stream.open_features()
    stream.close_features()
    assert log == ["open a", "open b", "close b", "close a"]
    stream.close_features()  # twice: nothing more
    assert len(log) == 4


async def test_a_feature_answers_its_control_and_opens_and_closes_with_the_port():
    made: list[Probe] = []

    def probe(stream):
        made.append(Probe(stream))
        return made[-1]

    async with running_gateway(SimulatorSource("rest", 50.0), features=[probe]) as gw:
        assert made[0].events == ["open"]
        async with connect(gw.url) as ws:
            hello = json.loads(await asyncio.wait_for(ws.recv(), timeout_s(10)))
            assert hello["probe_hello"] == 1
            reply, _ = await ask(ws, {"type": "probe", "n": 3})
            assert reply["type"] == "ack" and reply["seen"] == 3
        assert gw.server.health(gw)["probe_health"] == {"open": True}
    assert made[0].events == ["open", "close"]


async def test_a_feature_is_told_of_a_source_swapped_in_before_the_old_one_goes():
    async with running_gateway(SimulatorSource("rest", 50.0), features=[Probe]) as gw:
        old, new = gw.source, SimulatorSource("motion", 50.0)
        gw.replace_source(new)
        assert gw.feature("probe").replaced == [(new, old)] and gw.source is new
