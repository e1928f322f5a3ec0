"""The lab outlets: Lab Streaming Layer (gateway/outputs/lsl.py) read by a pylsl inlet, and OSC
(gateway/outputs/osc.py) read by python-osc, both against what /ws viewers get."""

from __future__ import annotations

import asyncio
import json
import os
import re
import socket
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

# liblsl reads its configuration once, when it loads: discovery stays on this machine (IPv4 only)
os.environ["LSLAPICFG"] = str(Path(__file__).with_name("lsl_api.cfg"))

import pylsl  # noqa: E402
from pythonosc.dispatcher import Dispatcher  # noqa: E402
from pythonosc.osc_packet import OscPacket  # noqa: E402
from pythonosc.parsing import ntp  # noqa: E402
from pythonosc.osc_tcp_server import ThreadingOSCTCPServer  # noqa: E402
from websockets.asyncio.client import connect  # noqa: E402

from conftest import timeout_s  # noqa: E402
from gateway_harness import running_gateway, samples_of, wait_until  # noqa: E402

from gateway.outputs import lsl, osc  # noqa: E402
from gateway.sources import open_source  # noqa: E402


def _values(sample: dict) -> list[float]:
    q = sample["q"]
    return [q["w"], q["x"], q["y"], q["z"], *sample["accel_mps2"], *sample["gyro_radps"], *sample["mag_uT"]]


async def _collect(viewer, into: list) -> None:
    while True:
        into.extend(samples_of(json.loads(await viewer.recv())))


def _pull(name: str, count: int) -> tuple[pylsl.StreamInfo, list, list, float]:
    """(full info, samples, time stamps, time correction) from an inlet that resolved the stream by name."""
    found = pylsl.resolve_byprop("name", name, timeout=timeout_s(10))
    assert found, f"no LSL stream named {name!r}"
    inlet = pylsl.StreamInlet(found[0], max_buflen=60)
    info = inlet.info(timeout=timeout_s(5))
    samples, stamps = [], []
    deadline = time.monotonic() + timeout_s(20)
    while len(samples) < count and time.monotonic() < deadline:
        chunk, ts = inlet.pull_chunk(timeout=0.5, max_samples=count - len(samples))
        samples += chunk
        stamps += ts
    correction = inlet.time_correction(timeout=timeout_s(5))
    inlet.close_stream()
    return info, samples, stamps, correction


@pytest.mark.slow
async def test_an_lsl_inlet_gets_the_samples_ws_viewers_get_on_the_mapped_clock():
    source = open_source("sim@200")[0]
    async with running_gateway(source, filter_name="vqf") as gateway:
        async with connect(gateway.url) as viewer:
            ws: list[dict] = []
            reader = asyncio.create_task(_collect(viewer, ws))
            outlets = lsl.start_outlets([gateway])
            try:
                info, got, stamps, correction = await asyncio.to_thread(_pull, "imuscope-main", 500)
                await wait_until(lambda: len(ws) > 0 and ws[-1]["t"] + 1e-9 >= 0, what="viewer samples")
                health = gateway.health()
                stats_link = gateway.link_stats()
            finally:
                lsl.stop_outlets(outlets)
                reader.cancel()
    assert len(got) == 500
    assert (info.type(), info.channel_count(), info.nominal_srate()) == ("IMU", 13, 200.0)
    assert info.source_id() == f"imuscope/{source.device_name()}/main"  # the device: the same after a restart
    assert info.get_channel_labels() == [c[0] for c in lsl.FULL_CHANNELS]
    assert info.get_channel_units()[4:] == ["m/s^2"] * 3 + ["rad/s"] * 3 + ["uT"] * 3
    offset = float(info.desc().child("imuscope").child_value("clock_offset_s"))
    assert abs(correction) < 0.005  # the same machine: the inlet's clock is the outlet's
    # the same values, in the same order, as the /ws viewer got them
    rows = [_values(s) for s in ws]
    first = rows.index(list(got[0]))
    assert [list(v) for v in got] == rows[first:first + 500]
    stamps = np.asarray(stamps)
    assert np.all(np.diff(stamps) > 0)
    mapped = np.array([s["t"] for s in ws[first:first + 500]]) + offset
    assert np.max(np.abs(stamps - mapped)) < 0.005
    assert health["lsl"]["state"] == "streaming" and health["lsl"]["pushed"] >= 500 and health["lsl"]["resyncs"] == 0
    assert stats_link["lsl"] == "streaming"
    assert gateway.feature("lsl") is None and source  # stopped: taken off the stream
    # the stream is gone from the network once stopped
    assert await asyncio.to_thread(pylsl.resolve_byprop, "name", "imuscope-main", 1, 0.5) == []


async def test_the_orientation_only_outlet_carries_the_quaternion():
    source = open_source("sim@100")[0]
    async with running_gateway(source) as gateway:
        outlets = lsl.start_outlets([gateway], orientation_only=True)
        try:
            info, got, _, _ = await asyncio.to_thread(_pull, "imuscope-main", 20)
        finally:
            lsl.stop_outlets(outlets)
    assert (info.type(), info.channel_count()) == ("MoCap", 4)
    assert info.get_channel_labels() == ["qw", "qx", "qy", "qz"]
    assert len(got) == 20 and all(abs(np.linalg.norm(v) - 1) < 1e-5 for v in got)


def test_without_liblsl_the_gateway_goes_on_after_one_line(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "pylsl", None)  # import pylsl now raises ImportError
    assert lsl.start_outlets([object()]) == []
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and out[0].startswith("imuscope: warning: LSL is not available") and \
        out[0].endswith("going on without LSL")


class _OscRecorder:
    """What a python-osc server got: (address, args) in order."""

    def __init__(self) -> None:
        self.got: list[tuple[str, tuple]] = []
        self.lock = threading.Lock()
        self.dispatcher = Dispatcher()
        self.dispatcher.set_default_handler(self.handle)

    def handle(self, address: str, *args) -> None:
        with self.lock:
            self.got.append((address, args))

    def count(self, address: str) -> int:
        with self.lock:
            return sum(1 for a, _ in self.got if a == address)


@pytest.mark.slow
async def test_an_osc_tcp_server_gets_bundles_at_the_asked_rate_with_floats():
    recorder = _OscRecorder()
    server = ThreadingOSCTCPServer(("127.0.0.1", 0), recorder.dispatcher, mode="1.1")
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        source = open_source("sim@200")[0]
        async with running_gateway(source) as gateway:
            async with connect(gateway.url) as viewer:
                ws: list[dict] = []
                reader = asyncio.create_task(_collect(viewer, ws))
                outputs = osc.start_outputs(("127.0.0.1", server.server_address[1]), 25.0, True, [gateway])
                try:
                    await wait_until(lambda: recorder.count("/imuscope/main/quaternion") >= 40, timeout=20,
                                     what="40 OSC quaternions")
                    snapshot = gateway.health()["osc"]
                finally:
                    osc.stop_outputs(outputs)
                    reader.cancel()
    finally:
        server.shutdown()
        server.server_close()
    with recorder.lock:
        got = list(recorder.got)
    addresses = {a for a, _ in got}
    assert addresses == {f"/imuscope/main/{n}" for n in ("quaternion", "euler", "accel", "gyro", "mag")}
    for address, args in got:
        assert all(isinstance(v, float) for v in args)
        assert len(args) == (4 if address.endswith("quaternion") else 3)
    # each quaternion is one of the viewer's samples (as float32), 1/25 s of sensor time apart
    by_q = {tuple(np.float32([s["q"][k] for k in "wxyz"]).tolist()): s["t"] for s in ws}
    times = [by_q[tuple(args)] for a, args in got if a.endswith("quaternion") if tuple(args) in by_q]
    assert len(times) >= 30
    assert np.allclose(np.diff(times), 0.04, atol=1e-6)
    assert snapshot["state"] == "connected" and snapshot["to"].startswith("tcp://127.0.0.1:")
    assert snapshot["bundles"] >= 40 and snapshot["dropped"] == 0


async def test_osc_over_udp_is_one_time_tagged_bundle_per_sample():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    loop = asyncio.get_running_loop()
    source = open_source("sim@100")[0]
    async with running_gateway(source) as gateway:
        async with connect(gateway.url) as viewer:
            ws: list[dict] = []
            reader = asyncio.create_task(_collect(viewer, ws))
            outputs = osc.start_outputs(("127.0.0.1", sock.getsockname()[1]), 10.0, False, [gateway])
            try:
                datagrams = []
                async with asyncio.timeout(timeout_s(10)):
                    while len(datagrams) < 5:
                        datagrams.append(await loop.sock_recv(sock, 65536))
                await wait_until(lambda: ws and ws[-1]["t"] >= gateway.pipeline._last_t_s - 1e-9 and
                                 len(ws) > 50, what="the viewer's samples")
            finally:
                osc.stop_outputs(outputs)
                reader.cancel()
                sock.close()
    def key(q, gyro):
        return tuple(np.float32(q).tolist()), tuple(np.float32(gyro).tolist())
    rx_by_values = {key([s["q"][k] for k in "wxyz"], s["gyro_radps"]): s["rx"] for s in ws}
    for dgram in datagrams:
        assert dgram.startswith(b"#bundle\x00")
        packet = OscPacket(dgram)
        tags = {m.message.address: m.message.dgram.split(b",", 1)[1][:5] for m in packet.messages}
        assert tags["/imuscope/main/quaternion"] == b"ffff\x00"
        assert tags["/imuscope/main/euler"] == b"fff\x00\x00"
        time_tag = ntp.ntp_to_system_time(dgram[8:16])  # the bundle's own (OscPacket's parse is off)
        params = {m.message.address.rsplit("/", 1)[1]: m.message.params for m in packet.messages}
        rx = rx_by_values[key(params["quaternion"], params["gyro"])]
        assert abs(time_tag - rx) < 1e-6  # the sample's receive time


def test_osc_destination_parsing():
    assert osc.destination("9000") == ("127.0.0.1", 9000)
    assert osc.destination("192.168.1.5:9000") == ("192.168.1.5", 9000)
    assert osc.destination("[::1]:9000") == ("::1", 9000)
    for bad in ("x", "host:", "host:0", ":9000x", "1:70000"):
        with pytest.raises(Exception):
            osc.destination(bad)


def test_the_gateway_starts_both_outlets_shows_them_in_healthz_and_stops_cleanly(gateway_process):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    try:
        g = gateway_process("--source", "sim@100", "--lsl", "--osc", str(sock.getsockname()[1]), "--osc-rate", "20")
        g.wait_for_line("LSL outlets imuscope-main")
        g.wait_for_line("OSC to udp://127.0.0.1:")
        sock.settimeout(timeout_s(10))
        assert sock.recv(65536).startswith(b"#bundle\x00")
        deadline = time.monotonic() + timeout_s(10)
        while True:
            with urllib.request.urlopen(g.http_url + "/healthz", timeout=timeout_s(5)) as r:
                health = json.loads(r.read())
            if health["lsl"]["state"] == "streaming" or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        assert health["lsl"]["state"] == "streaming"
        assert re.fullmatch(r"imuscope/sim[\w-]*/main", health["lsl"]["source_id"])  # imuscope/DEVICE/STREAM
        assert health["osc"]["state"] == "sending" and health["osc"]["rate_hz"] == 20
        output = g.stop()
        assert g.proc.returncode == 0 and "stopped after" in output and "Traceback" not in output
    finally:
        sock.close()
