"""`python -m gateway flash` against a simulated UNO that runs the real Optiboot: the path a user takes.

The board (firmware/sim, `imuscope_sim --boot`): an ATmega328P in simavr with Optiboot in its
512-byte boot section (BOOTRST: execution starts at 0x7E00), an erased application flash, the
sensor models on I2C and UART0 on a pty; every open of the pty resets it with EXTRF, like the
UNO's DTR. The real avrdude uploads through it, the board boots what was written, and the gateway
reads the samples. Nothing is stubbed. The bootloader is Debian's Optiboot source built to fit
(firmware/Makefile: the prebuilt hex Debian ships runs past the boot section).
"""

from __future__ import annotations

import asyncio
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import serial

from conftest import ROOT, timeout_s
from gateway.sample import ImuSample
from gateway.sources.base import SourceStatus
from gateway.sources.serial_port import SerialSource

FIRMWARE = ROOT / "firmware"
HARNESS = FIRMWARE / "build" / "imuscope_sim"
OPTIBOOT_SOURCE = Path("/usr/share/arduino/hardware/arduino/avr/bootloaders/optiboot/optiboot.c")
OPTIBOOT_SHIPPED = OPTIBOOT_SOURCE.with_name("optiboot_atmega328.hex")
OPTIBOOT = FIRMWARE / "build" / "optiboot" / "optiboot_atmega328.hex"
IMAGE = FIRMWARE / "build" / "imuscope.hex"
PROG = "python -m gateway flash"


def hex_data(path: Path) -> dict[int, int]:
    """{address: byte} of an Intel HEX file's data records (16-bit addresses: enough for a 328P)."""
    out = {}
    for line in path.read_text().split():
        rec = bytes.fromhex(line[1:])
        if rec[3] == 0x00:
            addr = rec[1] << 8 | rec[2]
            out.update({addr + i: b for i, b in enumerate(rec[4:4 + rec[0]])})
    return out


def run_flash(*args: str, env: dict | None = None, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gateway", "flash", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout_s(timeout), env=env)


def ihex_record(addr: int, data: bytes) -> str:
    body = bytes([len(data), addr >> 8, addr & 0xFF, 0x00]) + data
    return ":" + (body + bytes([-sum(body) & 0xFF])).hex().upper()


def last_line(text: str) -> str:
    return text.strip().splitlines()[-1]


@pytest.fixture(scope="module")
def built():
    """The harness, Optiboot and the firmware images; a missing tool fails with one line, never skips.
    Every test taking it (or `uno`) is marked `external`: it needs the AVR toolchain and avrdude."""
    if shutil.which("avrdude") is None:
        pytest.fail("avrdude is not installed (apt-get install avrdude; scripts/install-system-deps.sh does it)",
                    pytrace=False)
    if not OPTIBOOT_SOURCE.is_file() or not OPTIBOOT_SHIPPED.is_file():
        pytest.fail(f"Optiboot is missing ({OPTIBOOT_SOURCE.parent}: apt-get install arduino-core-avr)", pytrace=False)
    result = subprocess.run(["make", "-s", "-C", str(FIRMWARE), "sim-boot"], capture_output=True, text=True,
                            timeout=timeout_s(600))
    if result.returncode != 0:
        pytest.fail(f"make -C firmware sim-boot failed: {last_line(result.stderr or result.stdout or '?')}",
                    pytrace=False)


class SimulatedUno:
    """`imuscope_sim --boot OPTIBOOT --pty`: a powered-on UNO with only its bootloader, on `self.port`."""

    def __init__(self, tmp_path: Path) -> None:
        self.port = str(tmp_path / "tty")
        self.log = open(tmp_path / "harness.log", "w+")
        self.proc = subprocess.Popen([str(HARNESS), "--boot", str(OPTIBOOT), "--pty", "--pty-link", self.port, "rest"],
                                     stderr=self.log, stdout=subprocess.DEVNULL)
        deadline = time.monotonic() + timeout_s(20)
        while not os.path.exists(self.port):
            assert self.proc.poll() is None, f"the harness stopped: {self.output()}"
            assert time.monotonic() < deadline, "the harness did not open its pty"
            time.sleep(0.02)

    def output(self) -> str:
        self.log.seek(0)
        return self.log.read()

    def stop(self) -> str:
        self.proc.terminate()
        self.proc.wait(timeout_s(10))
        return self.output()


@pytest.fixture
def uno(built, tmp_path):
    board = SimulatedUno(tmp_path)
    yield board
    if board.proc.poll() is None:
        board.stop()


async def first_samples(port: str, count: int) -> tuple[list, list[str], dict]:
    """The gateway's serial source on the port: its first `count` samples, status details and link counters."""
    source = SerialSource(port, 115200)
    samples, statuses = [], []
    try:
        async with asyncio.timeout(timeout_s(30)):
            async for event in source.events():
                if isinstance(event, SourceStatus):
                    statuses.append(event.detail)
                elif isinstance(event, ImuSample):
                    samples.append(event)  # (the SourceFormat announcement is neither)
                if len(samples) == count:
                    break
        return samples, statuses, source.stats()
    finally:
        source.close()


@pytest.mark.external
async def test_avrdude_flashes_the_firmware_through_optiboot_and_the_gateway_streams_it(uno, tmp_path):
    # before: avrdude reads the board back through the bootloader: only Optiboot, the application flash erased
    before = tmp_path / "before.hex"
    read = subprocess.run(["avrdude", "-p", "atmega328p", "-c", "arduino", "-P", uno.port, "-b", "115200",
                           "-U", f"flash:r:{before}:i"], capture_output=True, text=True, timeout=timeout_s(60))
    assert read.returncode == 0, last_line(read.stderr)
    on_board = {a: b for a, b in hex_data(before).items() if b != 0xFF}
    bootloader = {a: b for a, b in hex_data(OPTIBOOT).items() if b != 0xFF}
    assert on_board == bootloader and min(on_board) == 0x7E00

    flashed = run_flash("--port", uno.port)
    assert flashed.returncode == 0, last_line(flashed.stderr)
    image_bytes = len(hex_data(IMAGE))
    summary = re.search(r"flashed (\d+) bytes and verified them in ([\d.]+) s", flashed.stdout)
    assert summary and int(summary.group(1)) == image_bytes, flashed.stdout
    print(f"avrdude write + verify through the simulated Optiboot: {summary.group(2)} s")
    assert "Writing | ####" in flashed.stderr and "bytes of flash verified" in flashed.stderr  # its progress, shown
    # the INFO frame of the new firmware, as the modelled sensors answer it
    running = last_line(flashed.stdout)
    assert re.fullmatch(r"running: firmware \d+\.\d+\.\d+ \(protocol v1\), 200 Hz at 115200 baud, "
                        r"accel 0x19 id 0x33, gyro 0x6b WHO_AM_I 0xd7, mag 0x1e id 0x48", running), running

    # then the gateway's serial source streams it: the boot INFO, then samples in SI units, no gaps
    samples, statuses, link = await first_samples(uno.port, 200)
    assert link["format"] == "protocol_v1" and link["device"]["gyro"]["whoami"] == 0xD7 and link["seq_gaps"] == 0
    assert any(d.startswith("firmware ") and "gyro 0x6b" in d for d in statuses), statuses
    at_rest = samples[-1]
    assert abs(sum(a * a for a in at_rest.accel_mps2) ** 0.5 - 9.81) < 0.2  # the models' gravity, in m/s^2
    assert at_rest.gyro_radps is not None and any(s.mag_uT is not None for s in samples[-20:])
    seqs = [s.seq for s in samples]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))

    # every program that opened the port reset the board: avrdude reading, the flash command's port check,
    # avrdude writing, the flash command's INFO check, the gateway
    log = uno.stop()
    assert log.count("reset into the bootloader") == 5, log


@pytest.mark.external
def test_the_legacy_build_flashes_and_its_lines_are_recognized(uno):
    flashed = run_flash("--port", uno.port, "--legacy")
    assert flashed.returncode == 0, last_line(flashed.stderr)
    assert "image: firmware/build/imuscope_legacy.hex (legacy, 115200 baud)" in flashed.stdout
    assert last_line(flashed.stdout).startswith("running: legacy firmware, `w x y z` lines")


@pytest.mark.external
def test_a_board_that_does_not_answer_its_bootloader_is_one_line_and_status_1(built, pty_port):
    result = run_flash("--port", pty_port.path, timeout=120)  # a serial line with nothing behind it
    assert result.returncode == 1
    assert re.fullmatch(rf"{PROG}: the board on /dev/pts/\d+ did not answer its bootloader \(avrdude: .*\): "
                        r"is it an UNO, is this its port, does it reset when the port opens\?",
                        last_line(result.stderr)), result.stderr


@pytest.mark.external
def test_a_port_in_use_is_one_line_and_status_1(built, pty_port):
    name = pty_port.path
    holder = serial.Serial(name, 115200, exclusive=True)  # as a running gateway holds it
    try:
        result = run_flash("--port", name)
    finally:
        holder.close()
    assert result.returncode == 1
    assert result.stderr == (f"{PROG}: {name} is in use by another program (the Arduino IDE's serial monitor, "
                             "another imuscope?): close it first\n")


@pytest.mark.external
@pytest.mark.parametrize("port, reason", [("/dev/imuscope-no-such-port", "no such port: /dev/imuscope-no-such-port"),
                                          ("/dev/null", "/dev/null is not a serial port")])
def test_a_wrong_port_is_one_line_and_status_1(built, port, reason):
    result = run_flash("--port", port)
    assert (result.returncode, result.stderr) == (1, f"{PROG}: {reason}\n")


def test_avrdude_missing_is_one_line_and_status_1(tmp_path):
    home = tmp_path / "home"  # (no Arduino IDE there either)
    result = run_flash("--port", "/dev/null", env={**os.environ, "PATH": str(tmp_path), "HOME": str(home)})
    assert (result.returncode, result.stderr) == (1, f"{PROG}: avrdude not found: install it (Debian/Ubuntu: "
                                                     "sudo apt-get install avrdude; macOS: brew install avrdude; "
                                                     "Windows: install the Arduino IDE, which brings its own), or "
                                                     "open firmware/imuscope/imuscope.ino in the Arduino IDE and "
                                                     "press Upload\n")


def test_the_arduino_ides_avrdude_is_found_with_its_own_config(tmp_path):
    from gateway.device.flash import find_avrdude
    tools = tmp_path / "home" / ".arduino15" / "packages" / "arduino" / "tools" / "avrdude"
    for version in ("6.3.0-arduino17", "8.0.0-arduino1"):
        (tools / version / "bin").mkdir(parents=True)
        (tools / version / "etc").mkdir()
        (tools / version / "etc" / "avrdude.conf").write_text("# conf\n")
        program = tools / version / "bin" / "avrdude"
        program.write_text("#!/bin/sh\n")
        program.chmod(0o755)
    env = {"PATH": str(tmp_path / "empty"), "HOME": str(tmp_path / "home")}
    with pytest.MonkeyPatch.context() as mp:
        for key, value in env.items():
            mp.setenv(key, value)
        newest = tools / "8.0.0-arduino1"
        assert find_avrdude("linux") == [str(newest / "bin" / "avrdude"), "-C", str(newest / "etc" / "avrdude.conf")]


@pytest.mark.parametrize("args", [["--baud", "9600"], ["--timeout", "0"], ["--bogus"]])
def test_bad_arguments_are_one_line_and_status_2(args):
    result = run_flash(*args)
    assert result.returncode == 2
    assert len(result.stderr.splitlines()) == 1 and result.stderr.startswith(f"{PROG}: error: ")


@pytest.mark.external
@pytest.mark.parametrize("records, reason", [
    ([(0x7FFE, b"\xff\xcf\x00\x00")], "outside the boot section 0x7E00-0x7FFF"),  # code past the 32 KiB flash
    ([(0x7FFC, b"\xff\xcf"), (0x7FFC, b"\x04\x04")], "overwrites bytes already loaded"),  # one address twice
])
def test_the_harness_refuses_a_bootloader_that_does_not_fit_the_boot_section(built, tmp_path, records, reason):
    # (Debian bookworm's prebuilt optiboot_atmega328.hex is such an image: 532 bytes, up to 0x8013)
    image = tmp_path / "boot.hex"
    image.write_text("\n".join([ihex_record(a, d) for a, d in records] + [":00000001FF"]) + "\n")
    result = subprocess.run([str(HARNESS), "--boot", str(image), "--pty"], capture_output=True, text=True,
                            timeout=timeout_s(20))
    assert result.returncode == 1 and reason in result.stderr, result.stderr


def test_an_installation_without_the_image_for_a_baud_rate_says_which_it_carries(tmp_path):
    from gateway.device.flash import FlashError, packaged_image
    for name in ("imuscope-115200.hex", "imuscope-1000000.hex", "imuscope_legacy-115200.hex"):
        (tmp_path / name).write_text(":00000001FF\n")
    assert packaged_image(False, 1000000, tmp_path) == tmp_path / "imuscope-1000000.hex"
    with pytest.raises(FlashError) as caught:
        packaged_image(False, 500000, tmp_path)
    assert str(caught.value) == ("this installation carries firmware images for 115200 and 1000000 baud, not 500000: "
                                 "build that one in a checkout (make -C firmware BAUD=500000) or open "
                                 "firmware/imuscope/imuscope.ino in the Arduino IDE")
