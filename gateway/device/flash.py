"""Flashing the UNO: build the firmware, upload it through the bootloader, check it runs (the command,
`python -m gateway flash`, is gateway/cli/flash.py).

    python -m gateway flash [--port PATH] [--legacy] [--baud N] [--timeout S]

1. The port: `--port`, else the first board the `auto` source would pick (sources/autodetect.py:
   Arduino VIDs first, then USB-serial bridges; /dev/serial/by-id paths). It is opened once,
   exclusively, to prove no other program (a running gateway, a serial monitor) holds it.
2. The image: in a checkout, `make -C firmware` (build/imuscope.hex, or build/imuscope_legacy.hex
   with --legacy; with --baud N != 115200, `make BUILD=build/baudN BAUD=N`): a no-op when up to date.
   Installed from the wheel (no firmware/ beside the package): the images it carries,
   gateway/package_data/firmware/imuscope[_legacy]-BAUD.hex (115200 and 1000000 baud).
3. avrdude (on PATH, else the one the Arduino IDE installs: AVRDUDE_LOCATIONS) with the UNO's
   bootloader settings (Optiboot, STK500v1 at 115200 baud):
   `avrdude -p atmega328p -c arduino -P PORT -b 115200 -D -U flash:w:FILE.hex:i`; its progress
   goes to stderr as it comes. Opening the port resets the UNO (DTR) into the bootloader.
4. The check: the port opened again at the firmware's baud (the board resets and boots the new
   firmware); the first bytes are decoded like any serial source (decoders/detect.py). Serial protocol:
   the INFO frame (firmware version, sample rate, each sensor's address and chip id) is printed;
   legacy: the first valid `w x y z` line.

`--baud` is the firmware's serial rate (it is compiled in); the bootloader always talks 115200.
Bad arguments: one line on stderr, exit 2. Failures (no board, no such port, port in use, avrdude
missing or failing, no answer after flashing): one line on stderr, exit 1.
"""

from __future__ import annotations

import glob
import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

import serial

from ..decoders.detect import PROTOCOL_V1, THESIS_LINES, AutoDecoder
from ..decoders.serial_protocol import InfoFrame, SerialProtocolDecoder
from ..sources.autodetect import find_boards
from ..sources.port_errors import BUSY, DENIED, IN_USE, MISSING, NOT_SERIAL, open_problem, permission_advice
from ..errors import RuntimeFailure

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"  # in a checkout
PACKAGED_FIRMWARE = Path(__file__).resolve().parents[1] / "package_data" / "firmware"  # in the wheel
SKETCH = "firmware/imuscope/imuscope.ino"
# Where the Arduino IDE puts its avrdude (IDE 2 and the boards manager: Arduino15/packages/...; IDE 1.8:
# hardware/tools/avr/), per OS; `~` and environment variables are expanded, the newest version wins.
AVRDUDE_LOCATIONS = {
    "win32": ["%LOCALAPPDATA%/Arduino15/packages/arduino/tools/avrdude/*/bin/avrdude.exe",
              "%ProgramFiles(x86)%/Arduino/hardware/tools/avr/bin/avrdude.exe",
              "%ProgramFiles%/Arduino/hardware/tools/avr/bin/avrdude.exe"],
    "darwin": ["~/Library/Arduino15/packages/arduino/tools/avrdude/*/bin/avrdude",
               "/Applications/Arduino.app/Contents/Java/hardware/tools/avr/bin/avrdude"],
    "linux": ["~/.arduino15/packages/arduino/tools/avrdude/*/bin/avrdude"],
}
NO_AVRDUDE = ("avrdude not found: install it (Debian/Ubuntu: sudo apt-get install avrdude; macOS: brew install "
              "avrdude; Windows: install the Arduino IDE, which brings its own), or open " + SKETCH +
              " in the Arduino IDE and press Upload")
BOOTLOADER_BAUD = 115200  # Optiboot on the UNO
FIRMWARE_BAUDS = (115200, 500000, 1000000)  # firmware/PROTOCOL.md section 4
DEFAULT_TIMEOUT_S = 10.0  # bootloader window (~1 s) + sensor setup + INFO, with room for a slow machine
READ_TIMEOUT_S = 0.1


class FlashError(RuntimeFailure):
    """A failure the user can act on; its text is the one line printed."""


# ---------------------------------------------------------------------------------------------
# the port


def find_avrdude(platform: str = sys.platform) -> list[str]:
    """The avrdude command: the one on PATH, else the Arduino IDE's (with its own avrdude.conf, which
    an IDE's avrdude may not find by itself). FlashError (NO_AVRDUDE) when there is none."""
    path = shutil.which("avrdude")
    if path is not None:
        return [path]
    key = "linux" if platform.startswith("linux") else platform
    for pattern in AVRDUDE_LOCATIONS.get(key, []):
        expanded = os.path.expanduser(os.path.expandvars(pattern))
        if "%" in expanded or "$" in expanded:  # a variable this machine does not set
            continue
        for found in sorted(glob.glob(expanded), key=_version_key, reverse=True):
            if os.path.isfile(found) and os.access(found, os.X_OK):
                conf = Path(found).parent.parent / "etc" / "avrdude.conf"
                return [found, "-C", str(conf)] if conf.is_file() else [found]
    raise FlashError(NO_AVRDUDE)


def _version_key(path: str) -> list:
    """Sort key: the path's numbers as numbers (6.3.0-arduino17 before 7.1)."""
    return [int(n) for n in re.findall(r"\d+", path)]


def find_board_port() -> str:
    boards = find_boards()
    if not boards:
        raise FlashError("no board found (no Arduino USB VID 0x2341/0x2A03, no CH340/FTDI/CP210x/PL2303 bridge): "
                         "plug it in or give --port PATH")
    path, label = boards[0]
    others = f" ({len(boards) - 1} more found: pick one with --port)" if len(boards) > 1 else ""
    print(f"board: {label} on {path}{others}", flush=True)
    return path


def describe_open_error(port: str, exc: Exception, platform: str = sys.platform) -> str:
    """One line for a port that cannot be opened: absent, held by another program, forbidden, not serial."""
    problem = open_problem(exc, platform)
    if problem == MISSING:
        return f"no such port: {port}"
    if problem == BUSY:
        return f"{port} is {IN_USE}"
    if problem == DENIED:
        return f"no permission to open {port} ({permission_advice(platform)})"
    if problem == NOT_SERIAL:
        return f"{port} is not a serial port"
    return f"cannot open {port}: {exc}"


def open_port(port: str, baud: int) -> serial.Serial:
    """Opens the port exclusively (like the serial source); FlashError with the reason if it cannot."""
    try:
        return serial.Serial(port, baud, timeout=READ_TIMEOUT_S, exclusive=True)
    except (serial.SerialException, OSError, ValueError) as exc:
        raise FlashError(describe_open_error(port, exc)) from None


def check_port_free(port: str) -> None:
    open_port(port, BOOTLOADER_BAUD).close()


# ---------------------------------------------------------------------------------------------
# the image


def image_path(legacy: bool, baud: int) -> Path:
    build = FIRMWARE / "build" if baud == 115200 else FIRMWARE / "build" / f"baud{baud}"
    return build / ("imuscope_legacy.hex" if legacy else "imuscope.hex")


def packaged_image(legacy: bool, baud: int, folder: Path = PACKAGED_FIRMWARE) -> Path:
    """The image the installed package carries; FlashError for a baud rate it has no image for."""
    image = folder / f"{'imuscope_legacy' if legacy else 'imuscope'}-{baud}.hex"
    if not image.is_file():
        carried = sorted({int(m.group(1)) for f in folder.glob("*.hex") if (m := re.search(r"-(\d+)\.hex$", f.name))})
        bauds = " and ".join(map(str, carried)) or "no"
        raise FlashError(f"this installation carries firmware images for {bauds} baud, not {baud}: build that one "
                         f"in a checkout (make -C firmware BAUD={baud}) or open {SKETCH} in the Arduino IDE")
    print(f"image: {image.name} from the package ({'legacy' if legacy else 'protocol v1'}, {baud} baud)",
          flush=True)
    return image


def build_image(legacy: bool, baud: int) -> Path:
    """`make -C firmware` (both modes, size budget checked); a no-op when up to date. Installed from
    the wheel (no firmware/Makefile beside the package): the packaged image, nothing is built."""
    if not (FIRMWARE / "Makefile").is_file():
        return packaged_image(legacy, baud)
    variant = [] if baud == 115200 else [f"BUILD=build/baud{baud}", f"BAUD={baud}"]
    cmd = ["make", "-s", "-C", str(FIRMWARE), *variant]
    try:
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise FlashError(f"cannot build the firmware ({shlex.join(cmd)}): {exc}") from None
    if result.returncode != 0:
        last = (result.stderr or result.stdout).strip().splitlines()[-1:] or ["(no output)"]
        raise FlashError(f"building the firmware failed ({shlex.join(cmd)}): {last[0]}")
    image = image_path(legacy, baud)
    if not image.is_file():
        raise FlashError(f"the build did not produce {image}")
    print(f"image: {image.relative_to(FIRMWARE.parent)} ({'legacy' if legacy else 'protocol v1'}, {baud} baud)",
          flush=True)
    return image


# ---------------------------------------------------------------------------------------------
# avrdude


def avrdude_command(avrdude: list[str], port: str, image: Path) -> list[str]:
    return [*avrdude, "-p", "atmega328p", "-c", "arduino", "-P", port, "-b", str(BOOTLOADER_BAUD), "-D",
            "-U", f"flash:w:{image}:i"]


def relay_output(stream, sink) -> str:
    """Copies a child's output to `sink` as it comes (progress bars too); returns all of it as text."""
    seen = bytearray()
    while chunk := stream.read1(4096):
        seen += chunk
        sink.write(chunk)
        sink.flush()
    return seen.decode("utf-8", "replace")


def upload(avrdude: list[str], port: str, image: Path) -> float:
    """Runs avrdude, its output on stderr; returns its wall time in seconds. FlashError on failure."""
    cmd = avrdude_command(avrdude, port, image)
    print(f"$ {shlex.join(cmd)}", flush=True)
    t0 = time.monotonic()
    try:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    except OSError as exc:
        raise FlashError(f"cannot run avrdude: {exc}") from None
    try:
        output = relay_output(proc.stdout, sys.stderr.buffer)
    finally:
        rc = proc.wait()
    seconds = time.monotonic() - t0
    if rc != 0 or "bytes of flash verified" not in output:
        raise FlashError(explain_avrdude_failure(port, output, rc))
    print(upload_summary(output, seconds), flush=True)
    return seconds


def upload_summary(output: str, seconds: float) -> str:
    """e.g. 'flashed 10352 bytes and verified them in 3.6 s (write 1.19 s, verify 1.20 s)'."""
    written = re.search(r"(\d+) bytes of flash written", output)
    bars = re.findall(r"(Writing|Reading) \|[ #]*\| 100% ([\d.]+)s", output)
    times = dict(bars)
    detail = (f" (write {times['Writing']} s, verify {times['Reading']} s)"
              if "Writing" in times and "Reading" in times else "")
    size = f"{written.group(1)} bytes" if written else "the image"
    return f"flashed {size} and verified them in {seconds:.1f} s{detail}"


def explain_avrdude_failure(port: str, output: str, rc: int) -> str:
    lines = [line.strip() for line in output.replace("\r", "\n").splitlines() if line.strip()]
    errors = [line for line in lines if "error" in line.lower() and "TIOCM" not in line]
    detail = (errors or lines or [f"exit status {rc}"])[-1]
    if any(s in output for s in ("not in sync", "not responding", "stk500_recv", "stk500_getsync")):
        return (f"the board on {port} did not answer its bootloader (avrdude: {detail}): is it an UNO, "
                "is this its port, does it reset when the port opens?")
    if "verification error" in output or "mismatch" in output:
        return f"avrdude wrote the image but verification failed on {port}: {detail}"
    return f"avrdude failed on {port}: {detail}"


# ---------------------------------------------------------------------------------------------
# the check


def describe_info(info: InfoFrame) -> str:
    """The INFO frame for people: versions, rate, each sensor's address and chip id (or NOT FOUND)."""
    parts = [f"firmware {'.'.join(map(str, info.fw_version))} (protocol v{info.protocol_version}), "
             f"{info.sample_rate_hz} Hz at {info.baud} baud"]
    parts.append(f"accel 0x{info.accel.addr:02x} id 0x{info.accel.id:02x}" if info.has_accel else "accel NOT FOUND")
    parts.append(f"gyro 0x{info.gyro.addr:02x} WHO_AM_I 0x{info.gyro.whoami:02x}" if info.has_gyro
                 else "gyro NOT FOUND")
    parts.append(f"mag 0x{info.mag.addr:02x} id 0x{info.mag.id:02x}" if info.has_mag else "mag NOT FOUND")
    return ", ".join(parts)


def running_firmware(decoder: AutoDecoder, legacy: bool) -> str | None:
    """What the decoded bytes show so far: a one-line description, or None while it is not clear yet."""
    inner = decoder.decoder
    if not legacy and decoder.format == PROTOCOL_V1 and isinstance(inner, SerialProtocolDecoder) and inner.info:
        return f"running: {describe_info(inner.info)}"
    if legacy and decoder.format == THESIS_LINES and inner.lines_ok > 0:
        notes = "".join(f"; board says: {c}" for c in inner.comments)
        return f"running: legacy firmware, `w x y z` lines ({inner.lines_ok} so far){notes}"
    if decoder.format is not None and decoder.format != (THESIS_LINES if legacy else PROTOCOL_V1):
        raise FlashError(f"after flashing, the board sends {decoder.format} data, not "
                         f"{'legacy lines' if legacy else 'protocol v1'}: wrong image?")
    return None


def verify_running(port: str, baud: int, legacy: bool, timeout_s: float) -> str:
    """Opens the port (the board resets and boots the new image) and waits for it to identify itself."""
    decoder = AutoDecoder()
    deadline = time.monotonic() + timeout_s
    with open_port(port, baud) as link:
        while time.monotonic() < deadline:
            try:
                decoder.feed(link.read(max(1, link.in_waiting)))
                link.write(decoder.data_to_send())  # GET_INFO if SAMPLEs come before any INFO
            except (serial.SerialException, OSError) as exc:
                raise FlashError(f"lost {port} while waiting for the firmware: {exc}") from None
            found = running_firmware(decoder, legacy)
            if found:
                return found
    what = "no `w x y z` line" if legacy else "no INFO frame"
    raise FlashError(f"{what} from {port} within {timeout_s:g} s after flashing: the board does not run "
                     f"the new firmware at {baud} baud")
