"""The board's rate and full scales without recompiling (gateway/device/settings.py, device_link.py,
device_config.py): the command-line options, the link budget, the commands through a pty-backed
board and through the real firmware in simavr, the operator-only `device` control, and a sensor
that appears after boot."""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import sys
import threading

import pytest
from websockets.asyncio.client import connect

from conftest import ROOT, PtyPort, timeout_s
from gateway_harness import ask, running_gateway, samples_of, wait_until

from gateway.device import link as dl
from gateway.device import settings as ds
from gateway.serve.access import AccessPolicy
from gateway.decoders import serial_protocol as p
from gateway.sources.serial_port import SerialSource
from gateway.units import RAD_PER_DEG, STANDARD_GRAVITY_M_S2


# ---------------------------------------------------------------- the command line

@pytest.mark.slow
@pytest.mark.parametrize("args, words", [
    (["--rate", "0"], "from 1 to 1000"),
    (["--rate", "12.5"], "from 1 to 1000"),
    (["--rate", "fast"], "1..1000 Hz"),
    (["--accel-fs", "3"], "2, 4, 8, 16 g"),
    (["--gyro-fs", "1000"], "245, 500, 2000 dps"),
    (["--gyro-fs", "nan"], "245, 500, 2000 dps"),
    (["--mag-fs", "2"], "1.3, 1.9, 2.5, 4, 4.7, 5.6, 8.1 gauss"),
    (["--source", "sim", "--rate", "100"], "work with serial and firmware-sim sources, not 'sim'"),
    (["--source", "serial:loop://@115200", "--rate", "400"],
     "400 Hz needs 120,000 bit/s; the link has 115,200"),
    (["--source", "firmware-sim:rest,gyro-late=soon"], "gyro-late=S wants a number of seconds > 0"),
    (["--source", "firmware-sim:rest,gyro-late=2,no-gyro"], "gyro-late and no-gyro contradict each other"),
])
def test_a_wrong_value_is_one_line_naming_the_allowed_ones(args, words):
    result = subprocess.run([sys.executable, "-m", "gateway", *args, "--port", "0"], cwd=ROOT,
                            capture_output=True, text=True, timeout=timeout_s(30))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], result.stderr
    assert "Traceback" not in result.stderr


def test_the_link_budget_in_figures():
    assert ds.needed_bps(400) == 120_000 and ds.needed_bps(200) == 60_000
    assert ds.budget_refusal(300, 115200) is None  # 78 % of the line
    assert ds.budget_refusal(307, 115200) is None and ds.budget_refusal(308, 115200) is not None
    assert ds.budget_refusal(400, 115200).startswith("400 Hz needs 120,000 bit/s; the link has 115,200")
    assert ds.budget_refusal(1000, 1_000_000) is None
    assert ds.link_use(200, 115200) == pytest.approx(0.5208, abs=1e-4)
    assert ds.max_rate_hz(115200) == 307


def _info(rate_hz=200, gyro_fs=245, whoami=0xD7) -> p.InfoFrame:
    return p.InfoFrame(1, (1, 0, 0), True, rate_hz, 115200, p.AccelInfo(0x19, 0x33, 400, 2, 1000.0),
                       p.GyroInfo(0x6B, whoami, 400, gyro_fs, 114.2857), p.MagInfo(0x1E, 0x48, 22000, 1300, 1100.0, 980.0))


def test_nothing_goes_out_before_the_info_and_a_refused_value_is_not_sent_again():
    link = dl.DeviceLink()
    future = link.want(ds.Wanted(rate_hz=100))
    assert link.step(0.0, None, []) == (b"", [])  # no INFO yet: wait
    boot = _info()
    data, _ = link.step(0.1, boot, [])
    assert data == p.encode_set_odr(p.Target.RATE, 100)
    data, notes = link.step(0.2, boot, [p.AckFrame(p.FrameType.SET_ODR, p.AckStatus.BAD_VALUE)])
    assert data == p.encode_get_info()
    assert notes == ["device: rate 100 Hz refused: the board does not support this value"]
    again = _info()
    link.step(0.3, again, [p.AckFrame(p.FrameType.GET_INFO, p.AckStatus.OK)])
    link.step(0.4 + dl.INFO_TIMEOUT_S * 2, again, [])
    outcome = future.result(timeout=0)
    assert outcome["ok"] is False and outcome["results"][0]["setting"] == "rate_hz"
    assert link.step(5.0, _info(), []) == (b"", [])  # a new INFO, still 200 Hz: not asked again


def test_no_answer_is_retried_then_given_up_and_an_l3gd20s_250_dps_counts_as_245():
    link = dl.DeviceLink()
    link.want(ds.Wanted(gyro_fs_dps=245))
    info = _info(gyro_fs=250, whoami=0xD4)
    assert dl.mismatches(link.wanted, info) == []
    link.want(ds.Wanted(gyro_fs_dps=500))
    sent = [link.step(t, info, [])[0] for t in (0.0, 0.1, 0.1 + dl.ACK_TIMEOUT_S, 0.2 + 2 * dl.ACK_TIMEOUT_S)]
    wire = p.encode_set_fs(p.Target.GYRO, 245)
    assert sent[0] == wire  # the first job (245) goes first, unanswered
    data, notes = link.step(0.3 + 3 * dl.ACK_TIMEOUT_S, info, [])
    assert sent.count(wire) == dl.MAX_TRIES and notes == [f"device: gyro ±245 °/s: no answer from the board "
                                                          f"after {dl.MAX_TRIES} tries"]
    assert data == p.encode_get_info()


# ---------------------------------------------------------------- a board on a pty (protocol v1)

LSB_PER_G = {2: 1000.0, 4: 500.0, 8: 250.0, 16: 1000.0 / 12}
LSB_PER_DPS = {245: 1000 / 8.75, 500: 1000 / 17.5, 2000: 1000 / 70}


class PtyBoard:
    """A protocol v1 board behind a pty, in a thread: INFO at boot, SAMPLEs at `rate_hz` (accel z
    1000 counts, gyro x 1000 counts), ACK + INFO for the commands, `reset()` as a DTR reset does."""

    def __init__(self, answer_sets: bool = True, link=None) -> None:
        self.link = link  # a stable path (like /dev/serial/by-id/...) that survives unplug() / plug()
        self._lock = threading.Lock()
        self.port: PtyPort | None = None
        self.master = None
        self.plug(boot=True)
        self.answer_sets = answer_sets
        self.commands: list[p.CommandFrame] = []
        self._stop = threading.Event()
        self.seq = 0
        self.boots = 0
        self.thread = threading.Thread(target=self._run, daemon=True)

    def plug(self, boot: bool = False) -> None:
        """A new pty (a replug); with `boot`, the board boots at once (else call reset() once the reader is back)."""
        with self._lock:
            if self.port is None:
                self.port = PtyPort(self.link)
            else:
                self.port.plug()
            self.master, self.path = self.port
            self._defaults()
            self._boot_pending = boot

    def unplug(self) -> None:
        with self._lock:
            self.port.unplug()
            self.master = None

    def _defaults(self) -> None:
        self.rate_hz, self.accel_fs, self.gyro_fs, self.streaming = 200, 2, 245, True

    def reset(self) -> None:
        with self._lock:
            self._defaults()
            self._boot_pending = True

    def info(self) -> p.InfoFrame:
        return p.InfoFrame(1, (1, 0, 0), self.streaming, self.rate_hz, 115200,
                           p.AccelInfo(0x19, 0x33, 400, self.accel_fs, LSB_PER_G[self.accel_fs]),
                           p.GyroInfo(0x6B, 0xD7, 400, self.gyro_fs, LSB_PER_DPS[self.gyro_fs]),
                           p.MagInfo(0x1E, 0x48, 22000, 1300, 1100.0, 980.0))

    def _write(self, data: bytes) -> None:
        try:
            if self.master is not None:
                os.write(self.master, data)
        except OSError:
            pass

    def _run(self) -> None:
        import select
        frames = p.FrameDecoder(types=p.HOST_TYPES)
        t_us = 0
        while not self._stop.is_set():
            with self._lock:
                master = self.master
                if master is not None and self._boot_pending:
                    self._boot_pending = False
                    self.boots += 1
                    self._write(b"\x00" + p.encode(self.info()))
            if master is None:  # unplugged
                self._stop.wait(0.02)
                continue
            try:
                ready, _, _ = select.select([master], [], [], 1 / self.rate_hz)
                data = os.read(master, 256) if ready else b""
            except (OSError, ValueError):  # unplugged meanwhile
                continue
            for cmd in frames.feed(data):
                self._handle(cmd)
            if self.streaming:
                t_us += round(1e6 / self.rate_hz)
                self._write(p.encode(p.SampleFrame(self.seq & 0xFFFF, t_us & 0xFFFFFFFF, (0, 0, 1000),
                                                   (1000, 0, 0), (100, 0, 0))))
                self.seq += 1

    def _handle(self, cmd: p.CommandFrame) -> None:
        with self._lock:
            self.commands.append(cmd)
            if cmd.command in (p.FrameType.SET_ODR, p.FrameType.SET_FS) and not self.answer_sets:
                return
            status, info = p.AckStatus.OK, False
            if cmd.command == p.FrameType.GET_INFO:
                info = True
            elif cmd.command == p.FrameType.START:
                self.streaming = True
            elif cmd.command == p.FrameType.STOP:
                self.streaming = False
            elif cmd.command == p.FrameType.SET_ODR and cmd.target == p.Target.RATE:
                self.rate_hz, info = cmd.value, True
            elif cmd.command == p.FrameType.SET_FS and cmd.target == p.Target.ACCEL and cmd.value in LSB_PER_G:
                self.accel_fs, info = cmd.value, True
            elif cmd.command == p.FrameType.SET_FS and cmd.target == p.Target.GYRO and cmd.value in LSB_PER_DPS:
                self.gyro_fs, info = cmd.value, True
            else:
                status = p.AckStatus.BAD_VALUE
            self._write(p.encode(p.AckFrame(cmd.command, status)))
            if info:
                self._write(p.encode(self.info()))

    def sets(self) -> list[tuple[int, int, int]]:
        with self._lock:
            return [(c.command, c.target, c.value) for c in self.commands
                    if c.command in (p.FrameType.SET_ODR, p.FrameType.SET_FS)]

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self.thread.join(timeout_s(5))
        if self.master is not None:
            self.unplug()


async def next_of(ws, kind: str, predicate=lambda m: True, timeout: float = 10.0) -> dict:
    async with asyncio.timeout(timeout_s(timeout)):
        while True:
            message = json.loads(await ws.recv())
            if message["type"] == kind and predicate(message):
                return message


async def test_command_line_settings_go_to_the_board_after_its_info_and_again_after_a_reset():
    with PtyBoard() as board:
        source = SerialSource(board.path, 115200)
        assert ds.apply_to_sources(ds.Wanted(rate_hz=100, accel_fs_g=8), [source]) is None
        async with running_gateway(source) as gw:
            await wait_until(lambda: board.rate_hz == 100 and board.accel_fs == 8, what="settings applied")
            assert board.sets() == [(p.FrameType.SET_ODR, p.Target.RATE, 100), (p.FrameType.SET_FS, p.Target.ACCEL, 8)]
            await wait_until(lambda: (source.device_info() or board.info()).sample_rate_hz == 100
                             and not source.device_link.busy, what="INFO re-read")
            async with connect(gw.url) as ws:
                hello = json.loads(await ws.recv())
                device = hello["device"]
                assert device["info"]["rate_hz"] == 100 and device["info"]["accel"]["fs_g"] == 8
                assert device["baud"] == 115200 and device["info"]["link_use"] == pytest.approx(0.2604, abs=1e-4)
                # the samples' scale follows: 1000 counts at +-8 g (250 counts per g) are 4 g
                sample = await next_of(ws, "sample", lambda m: m["accel_mps2"] is not None)
                assert sample["accel_mps2"][2] == pytest.approx(4 * STANDARD_GRAVITY_M_S2, rel=1e-6)
                # the board resets (DTR on a reopen, a brown-out): its boot INFO has the defaults again
                board.reset()
                await wait_until(lambda: board.boots == 2 and board.rate_hz == 100 and board.accel_fs == 8,
                                 what="settings applied again after the reset")
                assert len(board.sets()) == 4
                config = await next_of(ws, "config", lambda m: m["device"]["info"]["rate_hz"] == 100
                                       and m["device"]["info"]["accel"]["fs_g"] == 8)
                assert config["device"]["info"]["firmware"] == "1.0.0"


async def test_settings_are_applied_again_after_a_replug(tmp_path):
    with PtyBoard(link=tmp_path / "ttyACM-board") as board:
        source = SerialSource(board.path, 115200)
        assert ds.apply_to_sources(ds.Wanted(rate_hz=50, gyro_fs_dps=500), [source]) is None
        async with running_gateway(source) as gw:
            await wait_until(lambda: board.rate_hz == 50 and board.gyro_fs == 500, what="settings applied")
            async with connect(gw.url) as ws:
                json.loads(await ws.recv())
                board.unplug()
                await next_of(ws, "status", lambda m: m["state"] == "lost")
                board.plug()
                await next_of(ws, "status", lambda m: m["state"] == "reconnected")
                board.reset()  # the board boots (the UNO resets when the port opens): defaults again
                await wait_until(lambda: board.boots == 2 and board.rate_hz == 50 and board.gyro_fs == 500,
                                 what="settings applied again after the replug")
                config = await next_of(ws, "config", lambda m: m["device"]["info"]["rate_hz"] == 50
                                       and m["device"]["info"]["gyro"]["fs_dps"] == 500)
                assert config["device"]["info"]["streaming"] is True
        assert len(board.sets()) == 4


async def test_the_operator_sets_the_board_viewers_are_refused_and_everyone_gets_the_ack():
    access = AccessPolicy(share=True)
    with PtyBoard() as board:
        source = SerialSource(board.path, 115200)
        async with running_gateway(source, access=access) as gw:
            await wait_until(lambda: source.device_info() is not None, what="the board's INFO")
            async with connect(f"{gw.url}?token={access.operator_token}") as op, \
                    connect(f"{gw.url}?token={access.viewer_token}") as viewer:
                assert json.loads(await viewer.recv())["role"] == "viewer"
                assert json.loads(await op.recv())["role"] == "operator"
                reply, _ = await ask(viewer, {"type": "device", "action": "set", "rate_hz": 100})
                assert reply["error"] == "forbidden"
                reply, _ = await ask(op, {"type": "device", "action": "set", "rate_hz": 400})
                assert reply["error"] == "bad-value"
                assert reply["detail"].startswith("400 Hz needs 120,000 bit/s; the link has 115,200")
                reply, _ = await ask(op, {"type": "device", "action": "set", "gyro_fs_dps": 1000})
                assert reply["error"] == "bad-value" and "245, 500, 2000" in reply["detail"]
                assert board.sets() == []  # nothing refused reached the board
                reply, _ = await ask(op, {"type": "device", "action": "set", "gyro_fs_dps": 2000, "rate_hz": 50})
                assert reply["type"] == "ack" and reply["request"] == "device"
                assert reply["device"]["info"]["gyro"]["fs_dps"] == 2000 and reply["device"]["info"]["rate_hz"] == 50
                assert board.gyro_fs == 2000 and board.rate_hz == 50
                broadcast = await next_of(viewer, "device")
                assert broadcast["ok"] and "gyro ±2000 °/s: done" in broadcast["detail"]
                # the gyro's new scale in the samples: 1000 counts at 70 mdps a count are 70 dps
                sample = await next_of(viewer, "sample", lambda m: m["gyro_radps"] is not None
                                       and m["gyro_radps"][0] > 1.0)
                assert sample["gyro_radps"][0] == pytest.approx(70 * RAD_PER_DEG, rel=1e-6)
                reply, _ = await ask(op, {"type": "device", "action": "stop"})
                assert reply["type"] == "ack" and reply["device"]["info"]["streaming"] is False
                assert board.streaming is False
                reply, _ = await ask(op, {"type": "device", "action": "start"})
                assert reply["type"] == "ack" and reply["device"]["info"]["streaming"] is True
            # a new viewer gets the settings in its hello
            async with connect(f"{gw.url}?token={access.viewer_token}") as late:
                hello = json.loads(await late.recv())
                assert hello["device"]["info"]["gyro"]["fs_dps"] == 2000 and hello["device"]["info"]["rate_hz"] == 50


async def test_a_board_that_never_acknowledges_gives_a_clear_status():
    with PtyBoard(answer_sets=False) as board:
        source = SerialSource(board.path, 115200)
        async with running_gateway(source) as gw:
            await wait_until(lambda: source.device_info() is not None, what="the board's INFO")
            async with connect(gw.url) as ws:
                json.loads(await ws.recv())
                reply, others = await ask(ws, {"type": "device", "action": "set", "accel_fs_g": 4})
                assert reply["error"] == "device"
                assert reply["detail"] == f"accelerometer ±4 g: no answer from the board after {dl.MAX_TRIES} tries"
                statuses = [m["detail"] for m in others if m["type"] == "status"]
                assert any("no answer from the board" in d for d in statuses), statuses
                assert len(board.sets()) == dl.MAX_TRIES  # retried, then given up (no endless loop)


async def test_a_board_speaking_the_thesis_lines_has_no_configuration(pty_port):
    source = SerialSource(pty_port.path, 115200)
    async with running_gateway(source) as gw:
        async with connect(gw.url) as ws:
            json.loads(await ws.recv())
            pty_port.write(b"1.0000 0.0000 0.0000 0.0000\r\n" * 5)
            config = await next_of(ws, "config")  # the format is known: no filter, no board to set
            assert config["filter"] is None and config["device"] is None
            reply, _ = await ask(ws, {"type": "device", "action": "stop"})
            assert reply["error"] == "device"


async def test_sources_without_a_board_answer_the_control_clearly():
    from gateway.sources.simulated import SimulatorSource
    async with running_gateway(SimulatorSource()) as gw:
        async with connect(gw.url) as ws:
            hello = json.loads(await ws.recv())
            assert hello["device"] is None
            reply, _ = await ask(ws, {"type": "device", "action": "set", "rate_hz": 100})
            assert reply["error"] == "device" and "no board to configure" in reply["detail"]


# ---------------------------------------------------------------- the real firmware in simavr

def _accel_steps(samples, lsb_per_g):
    step = STANDARD_GRAVITY_M_S2 / lsb_per_g
    return [abs(a / step - round(a / step)) for s in samples for a in s["accel_mps2"]]


async def _samples(ws, n: int, timeout: float = 20.0) -> list[dict]:
    got: list[dict] = []
    async with asyncio.timeout(timeout_s(timeout)):
        while len(got) < n:
            got += [s for s in samples_of(json.loads(await ws.recv())) if s["accel_mps2"] is not None]
    return got


@pytest.mark.external
def test_firmware_sim_takes_the_command_line_settings_and_the_dashboard_control(gateway_process):
    g = gateway_process("--source", "firmware-sim:rest", "--rate", "100", "--accel-fs", "8", "--filter", "complementary")

    async def run() -> None:
        async with connect(g.ws_url) as ws:
            hello = json.loads(await ws.recv())
            deadline = asyncio.get_running_loop().time() + timeout_s(30)
            config = hello
            while not (config.get("device") and config["device"]["info"] and config["device"]["info"]["rate_hz"] == 100
                       and config["device"]["info"]["accel"]["fs_g"] == 8):
                assert asyncio.get_running_loop().time() < deadline, config
                config = await next_of(ws, "config", timeout=30)
            info = config["device"]["info"]
            assert info["gyro"]["whoami"] == 0xD7 and info["firmware"] == "1.0.0"
            samples = await _samples(ws, 60)
            samples = samples[-40:]
            # 100 Hz by sensor time; accel values are whole counts of 4 mg (+-8 g), gravity still ~9.81
            dt = [b["t"] - a["t"] for a, b in zip(samples, samples[1:])]
            assert max(dt) == pytest.approx(0.01, abs=2e-4) and min(dt) == pytest.approx(0.01, abs=2e-4)
            assert max(_accel_steps(samples, 250.0)) < 0.01  # (the wire rounds to 1e-4 m/s^2)
            assert max(_accel_steps(samples, 1000.0 / 12)) > 0.1  # not the 12 mg steps of +-16 g
            # gravity at the right scale (a stale +-2 g scale would read it 4 times too large); the
            # simulated chip has datasheet-sized zero-g offsets, hence the margin
            assert 7.0 < sum(a * a for a in samples[-1]["accel_mps2"]) ** 0.5 < 12.5
            # the operator's control on the real firmware: +-16 g, 50 Hz
            reply, _ = await ask(ws, {"type": "device", "action": "set", "accel_fs_g": 16, "rate_hz": 50}, timeout=20)
            assert reply["type"] == "ack", reply
            assert reply["device"]["info"]["accel"]["fs_g"] == 16 and reply["device"]["info"]["rate_hz"] == 50
            samples = [s for s in await _samples(ws, 60) if s["seq"] >= reply["from_seq"] + 5][-30:]
            dt = [b["t"] - a["t"] for a, b in zip(samples, samples[1:])]
            assert min(dt) == pytest.approx(0.02, abs=2e-4) and max(dt) == pytest.approx(0.02, abs=2e-4)
            assert max(_accel_steps(samples, 1000.0 / 12)) < 0.01

    asyncio.run(run())


@pytest.mark.external
def test_firmware_sim_a_gyro_that_appears_after_boot_is_reported(gateway_process):
    g = gateway_process("--source", "firmware-sim:rest,gyro-late=2", "--filter", "complementary")

    async def run() -> None:
        async with connect(g.ws_url) as ws:
            json.loads(await ws.recv())
            before: list[dict] = []
            async with asyncio.timeout(timeout_s(40)):
                while True:  # samples without gyro until the firmware finds it (a search every 3 s)
                    message = json.loads(await ws.recv())
                    before += samples_of(message)
                    if message["type"] == "status" and "gyro found" in message["detail"]:
                        break
            assert "gyro found at 0x6b" in message["detail"]
            assert before and all(s["gyro_radps"] is None for s in before)
            after: list[dict] = []  # in byte order: every sample after the status has the gyro
            config = None
            async with asyncio.timeout(timeout_s(20)):
                while config is None or len(after) < 20:
                    message = json.loads(await ws.recv())
                    after += samples_of(message)
                    if message["type"] == "config" and message["device"]["info"]["gyro"] is not None:
                        config = message
            assert config["device"]["info"]["gyro"]["fs_dps"] == 245
            assert all(s["gyro_radps"] is not None for s in after)

    asyncio.run(run())
