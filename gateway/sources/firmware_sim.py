"""`firmware-sim[:SCENARIO[,OPTION...]][@BAUD]`: the real firmware on a simulated UNO.

Builds what is missing (`make -C firmware sim`), starts the simavr harness (firmware/sim) with its
UART0 on a pty, feeds it the gateway simulator's sensor values as the ground truth its LSM303DLHC /
L3GD20H models convert, and reads the pty like any serial port. OPTIONs: `legacy` (the thesis-style
`w x y z` build), `no-accel`, `no-gyro`, `no-mag` (a sensor that never answers), `accel-late=S`,
`gyro-late=S`, `mag-late=S` (a sensor missing at boot that joins the bus after S simulated seconds:
the firmware finds it within ~3 s), `fast` (simulated time as fast as the harness runs, not paced
to the wall clock), `l3gd20` (the older L3GD20 gyro, WHO_AM_I 0xD4, in place of the L3GD20H). BAUD: 115200 (default) or 1000000.
"""

from __future__ import annotations

import ctypes
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from .simulator import SCENARIOS
from .base import SourceError, split_at
from .serial_port import DEFAULT_BAUD, SerialSource, baud_of_spec
from .simulated import simulator_for

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"
BUILD = FIRMWARE / "build"
HARNESS = BUILD / "imuscope_sim"
OPTIONS = ("legacy", "no-accel", "no-gyro", "no-mag", "fast", "l3gd20")
LATE_OPTIONS = ("accel-late", "gyro-late", "mag-late")  # NAME=SECONDS
BAUDS = (115200, 1000000)
MOTION_RATE_HZ = 400.0  # the sensors' output data rate: one ground-truth row per conversion
START_TIMEOUT_S = 20.0


def _die_with_parent() -> None:
    """In the child: get SIGTERM when the gateway dies, however it dies (Linux prctl)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def build_firmware() -> None:
    """`make -C firmware sim`: a no-op when everything is up to date."""
    try:
        result = subprocess.run(["make", "-s", "-C", str(FIRMWARE), "sim"], capture_output=True, text=True,
                                timeout=600)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise SourceError(f"firmware-sim: cannot build the firmware and harness: {exc}") from None
    if result.returncode != 0:
        last = (result.stderr or result.stdout).strip().splitlines()[-1:] or ["(no output)"]
        raise SourceError(f"firmware-sim: `make -C firmware sim` failed: {last[0]} "
                          "(needs gcc-avr avr-libc arduino-core-avr simavr libsimavr-dev libelf-dev)")


def motion_rows(scenario: str, seed: int, out) -> None:
    """Writes the simulator's sensor values as `t ax ay az gx gy gz mx my mz` rows until the pipe closes
    (the same simulator as `sim:SCENARIO`: `calibrate` has magnetometer iron to find)."""
    sim = simulator_for(scenario, MOTION_RATE_HZ, seed)
    try:
        for chunk in sim.chunks():
            rows = [f"{t:.6f} {a[0]:.5f} {a[1]:.5f} {a[2]:.5f} {g[0]:.6f} {g[1]:.6f} {g[2]:.6f} "
                    f"{m[0]:.3f} {m[1]:.3f} {m[2]:.3f}\n"
                    for t, a, g, m in zip(chunk.t_s.tolist(), chunk.accel_mps2.tolist(),
                                          chunk.gyro_radps.tolist(), chunk.mag_uT.tolist())]
            out.write("".join(rows))
            out.flush()
    except (BrokenPipeError, ValueError, OSError):
        pass  # the harness stopped


class FirmwareSimSource(SerialSource):
    kind = "firmware-sim"

    def __init__(self, scenario: str = "motion", options: tuple[str, ...] = (), baud: int = DEFAULT_BAUD,
                 seed: int = 1, spec: str = "") -> None:
        if scenario not in SCENARIOS:
            raise SourceError(f"firmware-sim: unknown scenario {scenario!r}; choose one of: {', '.join(SCENARIOS)}")
        late = {}
        for o in options:
            name, sep, value = o.partition("=")
            if name in LATE_OPTIONS:
                try:
                    seconds = float(value)
                except ValueError:
                    seconds = -1.0
                if not sep or not 0 < seconds < 1e6:
                    raise SourceError(f"firmware-sim: {name}=S wants a number of seconds > 0, got {o!r}")
                if f"no-{name.split('-')[0]}" in options:
                    raise SourceError(f"firmware-sim: {name} and no-{name.split('-')[0]} contradict each other")
                late[name] = seconds
        bad = [o for o in options if o not in OPTIONS and o.partition("=")[0] not in LATE_OPTIONS]
        if bad:
            raise SourceError(f"firmware-sim: unknown option {bad[0]!r}; options: {', '.join(OPTIONS)}, "
                              f"{', '.join(n + '=S' for n in LATE_OPTIONS)}")
        if baud not in BAUDS:
            raise SourceError(f"firmware-sim: baud must be one of {', '.join(map(str, BAUDS))}")
        if "legacy" in options and baud != 115200:
            raise SourceError("firmware-sim: the legacy build runs at 115200 baud")
        build_firmware()
        self._tmp = tempfile.TemporaryDirectory(prefix="imuscope-fwsim-")
        link = Path(self._tmp.name) / "tty"
        elf = BUILD / ("imuscope_legacy.elf" if "legacy" in options else
                       "imuscope.elf" if baud == 115200 else f"imuscope_{baud}.elf")
        args = [str(HARNESS), "--pty", "--pty-link", str(link), "--baud", str(baud), "--elf", str(elf), "--quiet"]
        args += [f"--{o}" for o in options if o.startswith("no-")]
        args += ["--fast"] if "fast" in options else []
        args += ["--gyro-whoami", "0xD4"] if "l3gd20" in options else []  # the older gyro (WHO_AM_I 0xD4)
        for name, seconds in late.items():
            args += [f"--{name}", f"{seconds:g}"]
        self.harness = subprocess.Popen(args + ["-"], stdin=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True,  # (preexec_fn: POSIX only; simavr runs on Linux)
                                        preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None)
        threading.Thread(target=motion_rows, args=(scenario, seed, self.harness.stdin), daemon=True,
                         name="firmware-sim-motion").start()
        self._wait_for_pty(link)
        what = "legacy `w x y z` firmware" if "legacy" in options else "imuscope firmware (protocol v1)"
        extra = "".join(f", {o}" for o in options if o != "legacy")
        super().__init__(str(link), baud, spec=spec or f"firmware-sim:{scenario}@{baud}",
                         description=f"{what} on a simulated UNO (simavr), scenario {scenario}, {baud} baud{extra}")
        self.scenario, self.seed, self.options = scenario, seed, options
        self.simulated_scenario = scenario

    @classmethod
    def from_spec(cls, rest: str, spec: str) -> FirmwareSimSource:
        """`firmware-sim[:SCENARIO[,OPTION...]][@BAUD]`: scenario `motion`, 115200 baud by default."""
        body, baud = split_at(rest)
        scenario, *options = (body or "motion").split(",")
        return cls(scenario or "motion", tuple(options), baud_of_spec(baud, spec), spec=spec)

    def device_name(self) -> str:
        """`firmware-sim-SCENARIO` (its port is a temporary pty, named anew every run): a device apart
        from the plain simulator's and per scenario, as `sim-SCENARIO`."""
        return f"{self.kind}-{self.scenario}"

    def _wait_for_pty(self, link: Path) -> None:
        deadline = time.monotonic() + START_TIMEOUT_S
        while not link.exists():
            if self.harness.poll() is not None:
                err = self.harness.stderr.read().strip().splitlines()[-1:] or ["(no output)"]
                raise SourceError(f"firmware-sim: the harness stopped: {err[0]}")
            if time.monotonic() > deadline:
                self.close()
                raise SourceError("firmware-sim: the harness did not open its pty")
            time.sleep(0.02)

    def close(self) -> None:
        if self.harness.poll() is None:
            self.harness.terminate()
            try:
                self.harness.wait(5)
            except subprocess.TimeoutExpired:
                self.harness.kill()
        self._tmp.cleanup()
