"""BROAD's real recordings through the whole simulated chain (issue 12): the feeder and the runner.

    trial window -> motion rows at each sensor's ODR -> imuscope_sim (the real firmware ELF, simavr,
    sensor models quantize at the configured full scale) -> pty -> `python -m gateway` (decode, default
    filter, --record) -> recorded quaternions at the board's sensor time -> RMSE against the optical truth

beside the direct path: the same window of the same trial straight into the same filter
(`benchmarks.accuracy.run_filter`, the metric `quat_errors_deg` / `rmse`: reused, not copied).

Feeder (`motion_rows`):
- Axes: BROAD's IMU frame is taken as the board's sensor frame unchanged (x->x, y->y, z->z; both are
  right-handed), so BROAD's truth (sensor -> ENU) is the truth of the board too: no rotation to undo.
- ODRs: what the firmware configures (`firmware/imuscope/config.h`: accel 400 Hz, gyro 400 Hz, mag
  220 Hz); the run checks the INFO frame says the same. Each sensor model converts at its own ticks
  k / ODR and takes the motion row in force then (firmware/sim/motion_input.c: the last row with
  t <= tick). The feeder writes one row at every tick of every sensor (the union of the tick times,
  written exactly: '%.17g' of the same double k / ODR the model computes), each column linearly
  interpolated from BROAD's 285.7 Hz at that row's time, so every sensor sees its own resampling.
- Units: SI (m/s^2 specific force, rad/s, uT) as the motion input takes them. The models scale to raw
  LSB with the datasheet sensitivity of the configured full scale, round and saturate: the feeder
  does not quantize (that would round twice).
- Full scales: the firmware's defaults (+-2 g, +-245 dps, +-1.3 gauss) clip BROAD's fast trials (up to
  1446 dps, 10 g), so by default (`full_scale="fit"`) each trial gets the smallest full scales the
  protocol offers that hold its window's peaks, set by SET_FS frames injected into the firmware's RX
  from simulated time SET_FS_AT_S, 0.1 s apart (`--send-at`); `full_scale="firmware"` keeps the defaults.
- Time: simulated time 0 is the AVR's power-on and motion row time 0 is the window's first BROAD
  sample; micros() runs on simulated time, so a sample's sensor time t (from the board's t_us) maps
  to BROAD time start_s + t. The truth is interpolated (normalized lerp) at exactly that time.

Window: a trial whole, or `seconds` of it starting LEAD_S before its first movement sample (the
filter starts at rest, as BROAD's trials do).
"""

from __future__ import annotations

import asyncio
import dataclasses
import json
import os
import re
import subprocess
import sys
import tempfile
import time
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from benchmarks import broad_data
from benchmarks.accuracy import quat_errors_deg, rmse, run_filter
from gateway.decoders.serial_protocol import encode_set_fs
from gateway.filters import FILTERS
from gateway.full_scales import ACCEL_FS_G, GYRO_FS_DPS, MAG_FS_GAUSS
from gateway.outputs.csv_recording import read_arrays
from gateway.units import STANDARD_GRAVITY_M_S2

ROOT = Path(__file__).resolve().parents[1]
FIRMWARE = ROOT / "firmware"
HARNESS = FIRMWARE / "build" / "imuscope_sim"
CONFIG_H = FIRMWARE / "imuscope" / "config.h"
LEAD_S = 10.0          # a short window starts this long before the trial's first movement sample
SET_FS_AT_S = 0.1      # simulated time of the first SET_FS frame: after the boot INFO, long before movement
SET_FS_EVERY_S = 0.1   # and of the next ones, one after the other
END_MARGIN_S = 5.0     # the harness runs on this long past the window (the pty buffers ~3 s at 200 Hz)
MAG_FS_MGAUSS = tuple(round(g * 1000) for g in MAG_FS_GAUSS)  # SET_FS takes milligauss
TARGET_ACCEL, TARGET_GYRO, TARGET_MAG = 1, 2, 3


class ChainError(RuntimeError):
    """The chain could not run (no harness, no data, a process that died): one line for people."""


# --------------------------------------------------------------------------- data


def trial_paths(selectors: list[str] | None = None) -> list[Path]:
    """The trials whose names start with one of `selectors` ('01' or '01_' ...), or all of them
    (benchmarks/broad_data.py finds them: $IMUSCOPE_BROAD_DIR or ../shared/data/broad)."""
    try:
        if not selectors:
            return broad_data.trial_paths()
        chosen: list[Path] = []
        for s in selectors:
            prefix = f"{int(s):02d}_" if s.isdigit() else s
            hits = broad_data.trial_paths((prefix,))
            if not hits:
                raise ChainError(f"no BROAD trial {s!r} in {broad_data.broad_dir()}")
            chosen += [p for p in hits if p not in chosen]
        return chosen
    except broad_data.BroadDataMissing as exc:
        raise ChainError(str(exc)) from None


@dataclass
class Window:
    """A stretch of one trial, in accuracy.py's array layout (t from 0 at the window's start)."""
    name: str
    start_s: float
    rate: float
    t: np.ndarray
    gyr: np.ndarray
    acc: np.ndarray
    mag: np.ndarray
    truth: np.ndarray
    mask: np.ndarray

    @property
    def duration_s(self) -> float:
        return float(self.t[-1])

    def arrays(self) -> dict:
        return {"t": self.t, "rate": self.rate, "gyr": self.gyr, "acc": self.acc, "mag": self.mag,
                "truth": self.truth, "mask": self.mask}


def trial_window(path: Path, seconds: float | None = None, lead_s: float = LEAD_S) -> Window:
    try:
        d = broad_data.load_broad(path)
    except broad_data.BroadDataMissing as exc:
        raise ChainError(str(exc)) from None
    n, rate = len(d["t"]), d["rate"]
    lo, hi = 0, n
    if seconds is not None:
        if not seconds > 0:
            raise ChainError(f"--seconds must be > 0, got {seconds}")
        first = int(np.argmax(d["mask"])) if d["mask"].any() else 0
        lo = max(0, first - int(round(lead_s * rate)))
        hi = min(n, lo + int(round(seconds * rate)) + 1)
    sl = slice(lo, hi)
    return Window(name=path.stem, start_s=lo / rate, rate=rate, t=np.arange(hi - lo) / rate,
                  gyr=d["gyr"][sl], acc=d["acc"][sl], mag=d["mag"][sl], truth=d["truth"][sl], mask=d["mask"][sl])


# --------------------------------------------------------------------------- the sensors' configuration


@dataclass(frozen=True)
class SensorConfig:
    """Rates and full scales of the three sensors (the protocol's units)."""
    accel_odr_hz: float
    gyro_odr_hz: float
    mag_odr_hz: float
    accel_fs_g: int
    gyro_fs_dps: int
    mag_fs_mgauss: int


def firmware_defaults(config_h: Path = CONFIG_H) -> SensorConfig:
    """The compile-time defaults the firmware configures at boot (its config.h)."""
    text = config_h.read_text()

    def define(name: str) -> int:
        m = re.search(rf"#define\s+{name}\s+(\d+)", text)
        if not m:
            raise ChainError(f"{config_h}: no #define {name}")
        return int(m.group(1))

    return SensorConfig(define("IMUSCOPE_ACCEL_ODR_HZ"), define("IMUSCOPE_GYRO_ODR_HZ"),
                        define("IMUSCOPE_MAG_ODR_CHZ") / 100.0, define("IMUSCOPE_ACCEL_FS_G"),
                        define("IMUSCOPE_GYRO_FS_DPS"), define("IMUSCOPE_MAG_FS_MGAUSS"))


def _smallest(choices, peak: float) -> int:
    return next((c for c in choices if c >= peak), choices[-1])


def fitting_config(w: Window, base: SensorConfig) -> SensorConfig:
    """base with the smallest full scales that hold the window's peaks (per axis)."""
    return SensorConfig(base.accel_odr_hz, base.gyro_odr_hz, base.mag_odr_hz,
                        _smallest(ACCEL_FS_G, float(np.abs(w.acc).max()) / STANDARD_GRAVITY_M_S2),
                        _smallest(GYRO_FS_DPS, float(np.degrees(np.abs(w.gyr)).max())),
                        _smallest(MAG_FS_MGAUSS, float(np.abs(w.mag).max()) * 10.0))  # uT -> mgauss


def clipped_share(w: Window, cfg: SensorConfig) -> float:
    """Share of the window's samples with an axis beyond the configured full scale."""
    over = ((np.abs(w.acc) > cfg.accel_fs_g * STANDARD_GRAVITY_M_S2).any(axis=1)
            | (np.degrees(np.abs(w.gyr)) > cfg.gyro_fs_dps).any(axis=1)
            | (np.abs(w.mag) * 10.0 > cfg.mag_fs_mgauss).any(axis=1))
    return float(over.mean())


# --------------------------------------------------------------------------- the feeder


def tick_times(duration_s: float, odr_hz: float) -> np.ndarray:
    """k / odr for k = 0.. up to duration_s: the same doubles the sensor models compute."""
    return np.arange(int(np.floor(duration_s * odr_hz)) + 1) / odr_hz


def motion_rows(w: Window, cfg: SensorConfig) -> np.ndarray:
    """(M, 10) rows `t ax ay az gx gy gz mx my mz` at the union of the three sensors' tick times."""
    t = np.unique(np.concatenate([tick_times(w.duration_s, hz) for hz in
                                  (cfg.accel_odr_hz, cfg.gyro_odr_hz, cfg.mag_odr_hz)]))
    cols = [np.interp(t, w.t, src[:, i]) for src in (w.acc, w.gyr, w.mag) for i in range(3)]
    return np.column_stack([t] + cols)


def write_motion(path: Path, rows: np.ndarray, w: Window) -> None:
    header = (f"BROAD {w.name} from {w.start_s:.3f} s, {w.duration_s:.3f} s: "
              "t_s ax ay az (m/s^2) gx gy gz (rad/s) mx my mz (uT), sensor frame = BROAD's IMU frame")
    np.savetxt(path, rows, fmt=["%.17g"] + ["%.9g"] * 9, header=header)


def set_fs_frames(cfg: SensorConfig, base: SensorConfig) -> list[bytes]:
    """The SET_FS wire frames that take the firmware from `base` to `cfg`'s full scales."""
    frames = []
    for target, want, have in ((TARGET_ACCEL, cfg.accel_fs_g, base.accel_fs_g), (TARGET_GYRO, cfg.gyro_fs_dps, base.gyro_fs_dps),
                               (TARGET_MAG, cfg.mag_fs_mgauss, base.mag_fs_mgauss)):
        if want != have:
            frames.append(encode_set_fs(target, want))
    return frames


# --------------------------------------------------------------------------- the chain


@dataclass
class ChainRun:
    t_s: np.ndarray              # sensor time of each recorded sample (board's t_us), s
    quat: np.ndarray             # (N, 4) the gateway's fused orientation, w x y z
    gyro_radps: np.ndarray       # (N, 3) what the gateway decoded (NaN: no reading in that sample)
    accel_mps2: np.ndarray
    mag_uT: np.ndarray
    link: dict                   # /healthz "link" at the end
    wall_s: float
    gateway_lines: list[str] = field(default_factory=list)


def _wait(predicate, timeout_s: float, what: str, procs=()) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        for name, p in procs:
            if p.poll() is not None:
                raise ChainError(f"{name} stopped (status {p.returncode}) while waiting for {what}")
        if time.monotonic() > deadline:
            raise ChainError(f"timed out after {timeout_s:.0f} s waiting for {what}")
        time.sleep(0.02)


def _stop(proc: subprocess.Popen | None) -> None:
    if proc is None or proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(10)


async def _follow(ws_url: str, until_s: float, timeout_s: float, gateway: subprocess.Popen,
                  harness: subprocess.Popen) -> None:
    """Reads a thinned stream (?fields=q&rate=5) until a sample's sensor time reaches until_s."""
    from websockets.asyncio.client import connect

    deadline, last_t, harness_ended = time.monotonic() + timeout_s, None, None
    async with connect(f"{ws_url}?fields=q&rate=5", max_size=2**22) as ws:
        while True:
            try:
                message = json.loads(await asyncio.wait_for(ws.recv(), 1.0))  # recv is cancellation-safe
            except TimeoutError:
                message = {"type": "none"}
            kind = message["type"]
            samples = [message] if kind == "sample" else message["samples"] if kind == "samples" else []
            if samples:
                last_t = samples[-1]["t"]
                if last_t >= until_s:
                    return
            now = time.monotonic()
            if gateway.poll() is not None:
                raise ChainError(f"the gateway stopped (status {gateway.returncode}) at sensor time {last_t} s")
            if harness.poll() is not None:
                harness_ended = harness_ended or now
                if now - harness_ended > 10.0:
                    raise ChainError(f"the harness ended (status {harness.returncode}) but the gateway got only "
                                     f"to sensor time {last_t} s of {until_s:.1f} s")
            if now > deadline:
                raise ChainError(f"timed out after {timeout_s:.0f} s at sensor time {last_t} s of {until_s:.1f} s")


def _healthz(http_url: str) -> dict:
    with urllib.request.urlopen(f"{http_url}/healthz", timeout=10) as r:
        return json.loads(r.read())


def build() -> None:
    """`make -C firmware sim` (the harness and the ELFs; a no-op when up to date)."""
    from gateway.sources.base import SourceError
    from gateway.sources.firmware_sim import HARNESS as SIM_HARNESS, build_firmware
    try:
        build_firmware()
    except SourceError as exc:
        raise ChainError(str(exc)) from None
    if SIM_HARNESS != HARNESS or not HARNESS.exists():
        raise ChainError(f"{HARNESS} is missing after `make -C firmware sim`")


def run_chain(w: Window, cfg: SensorConfig, base: SensorConfig, workdir: Path, timeout_s: float = 1800.0,
              filter_name: str = "vqf") -> ChainRun:
    """Feeds the window through harness -> pty -> gateway; returns what the gateway recorded."""
    build()
    motion, link, rec = workdir / "motion.txt", workdir / "tty", workdir / "fused.csv"
    write_motion(motion, motion_rows(w, cfg), w)
    # one command at a time: each is answered with ACK + INFO (~60 bytes, ~5 ms of the line), and two at
    # once would make the firmware drop a SAMPLE that finds no room (PROTOCOL.md section 4)
    sends = [a for i, f in enumerate(set_fs_frames(cfg, base))
             for a in ("--send-at", f"{SET_FS_AT_S + i * SET_FS_EVERY_S:.3f}", f.hex())]
    harness = gateway = None
    t0 = time.monotonic()
    try:
        with open(workdir / "harness.log", "w") as log:
            harness = subprocess.Popen([str(HARNESS), "--pty", "--pty-link", str(link), "--fast", "--quiet",
                                        "--duration-s", f"{w.duration_s + END_MARGIN_S:.3f}", *sends, str(motion)],
                                       stdout=subprocess.DEVNULL, stderr=log)
        _wait(link.exists, 60, "the harness's pty", [("the harness", harness)])
        gateway_log = workdir / "gateway.log"
        with open(gateway_log, "w") as log:  # a file, not a pipe nobody reads while it runs
            gateway = subprocess.Popen(
                [sys.executable, "-m", "gateway", "--source", f"serial:{link}", "--port", "0", "--filter", filter_name,
                 "--record", str(rec), "--calibration", str(workdir / "no-calibration.json"),
                 "--recordings-dir", str(workdir / "recordings")],
                cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, env={**os.environ, "PYTHONUNBUFFERED": "1"})
        listening = lambda: re.search(r"dashboard at (http://[^/\s]+)/", gateway_log.read_text())  # noqa: E731
        _wait(listening, 60, "the gateway to listen", [("the gateway", gateway)])
        http_url = listening().group(1)
        asyncio.run(_follow(http_url.replace("http://", "ws://") + "/ws", w.duration_s, timeout_s, gateway, harness))
        health = _healthz(http_url)
        _stop(gateway)  # SIGTERM: the recording is closed cleanly
    except (OSError, TimeoutError, ChainError) as exc:
        logs = " | ".join(p.read_text().strip().splitlines()[-1] for p in workdir.glob("*.log") if p.read_text().strip())
        raise ChainError(f"the chain failed: {exc}" + (f" (last log lines: {logs})" if logs else "")) from None
    finally:
        _stop(gateway)
        _stop(harness)
    lines = (workdir / "gateway.log").read_text().splitlines()
    arrays = read_arrays(rec)
    device = health["link"].get("device") or {}
    _check_device(device, cfg)
    return ChainRun(t_s=arrays.t_s, quat=arrays.quat, gyro_radps=arrays.gyro_radps, accel_mps2=arrays.accel_mps2,
                    mag_uT=arrays.mag_uT, link=health["link"], wall_s=time.monotonic() - t0, gateway_lines=lines)


def _check_device(device: dict, cfg: SensorConfig) -> None:
    """The INFO frame must report the rates the feeder resampled to and the full scales asked for."""
    want = {("accel", "odr_hz"): cfg.accel_odr_hz, ("gyro", "odr_hz"): cfg.gyro_odr_hz,
            ("mag", "odr_hz"): cfg.mag_odr_hz, ("accel", "fs_g"): cfg.accel_fs_g,
            ("gyro", "fs_dps"): cfg.gyro_fs_dps, ("mag", "fs_mgauss"): cfg.mag_fs_mgauss}
    for (sensor, key), value in want.items():
        got = (device.get(sensor) or {}).get(key)
        if got is None or abs(float(got) - float(value)) > 1e-6:
            raise ChainError(f"the firmware's INFO says {sensor} {key} = {got}, the feeder assumed {value}")


# --------------------------------------------------------------------------- scoring


def truth_at(w: Window, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(truth quaternions, movement mask) at window times t_s: normalized lerp between BROAD's samples
    (sign-aligned; NaN where either neighbour is NaN), the mask of the nearest sample."""
    x = np.clip(t_s * w.rate, 0, len(w.t) - 1)
    i = np.minimum(np.floor(x).astype(int), len(w.t) - 2)
    f = (x - i)[:, None]
    a, b = w.truth[i], w.truth[i + 1]
    b = np.where((np.sum(a * b, axis=1) < 0)[:, None], -b, b)
    q = (1 - f) * a + f * b
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q, w.mask[np.rint(x).astype(int)]


@dataclass
class TrialResult:
    """RMSE total / heading / inclination (deg) of the three paths, and the link's figures."""
    name: str
    start_s: float
    seconds: float
    config: SensorConfig
    clipped: float                         # share of the window's samples beyond a full scale
    chain: tuple[float, float, float]      # the gateway's own output
    refiltered: tuple[float, float, float]  # the gateway's decoded samples, filter rate = INFO's SAMPLE rate
    direct: tuple[float, float, float]     # BROAD's samples straight into the filter
    samples: int
    frames_lost: int
    seq_gaps: int
    crc_errors: int
    rate_hz: float                         # SAMPLE frames per second of sensor time
    link_bytes_per_s: float                # bytes read per second of sensor time
    wall_s: float

    @property
    def difference(self) -> tuple[float, float, float]:
        """chain - direct: what the firmware, quantization, link and the gateway cost."""
        return tuple(c - d for c, d in zip(self.chain, self.direct))

    @property
    def link_difference(self) -> tuple[float, float, float]:
        """refiltered - direct: the firmware, quantization and link alone (the filter told the rate)."""
        return tuple(c - d for c, d in zip(self.refiltered, self.direct))


def _in_window(w: Window, run: ChainRun) -> np.ndarray:
    return run.t_s <= w.duration_s


def score_chain(w: Window, run: ChainRun, quat: np.ndarray | None = None) -> tuple[float, float, float]:
    """RMSE of the chain's quaternions (the recorded ones, or `quat`) against the truth at their sensor time."""
    keep = _in_window(w, run)
    truth, mask = truth_at(w, run.t_s[keep])
    return rmse(quat_errors_deg(run.quat[keep] if quat is None else quat, truth), mask)


def filter_params(filter_name: str, rate_hz: float | None = None):
    """The filter's default parameters, with its `rate_hz` (if it has one) set."""
    params = FILTERS[filter_name]().params
    if rate_hz is not None and "rate_hz" in {f.name for f in dataclasses.fields(params)}:
        params = dataclasses.replace(params, rate_hz=rate_hz)
    return params


def refilter(w: Window, run: ChainRun, filter_name: str = "vqf", rate_hz: float | None = None) -> np.ndarray:
    """The filter over the samples the gateway decoded, offline, as the gateway runs it (per sample, at
    their sensor times); with `rate_hz`, told the sample rate instead of finding it out."""
    keep = _in_window(w, run)
    d = {"t": run.t_s[keep], "gyr": run.gyro_radps[keep], "acc": run.accel_mps2[keep], "mag": run.mag_uT[keep]}
    return run_filter(filter_name, d, True, filter_params(filter_name, rate_hz))


def score_direct(w: Window, filter_name: str = "vqf") -> tuple[float, float, float]:
    return rmse(quat_errors_deg(run_filter(filter_name, w.arrays(), True), w.truth), w.mask)


def run_trial(path: Path, seconds: float | None = None, full_scale: str = "fit", filter_name: str = "vqf",
              timeout_s: float = 1800.0) -> tuple[TrialResult, ChainRun, Window]:
    w = trial_window(path, seconds)
    if not w.mask.any():
        raise ChainError(f"{w.name}: no movement samples in the window (give more --seconds)")
    base = firmware_defaults()
    cfg = fitting_config(w, base) if full_scale == "fit" else base
    with tempfile.TemporaryDirectory(prefix="imuscope-broad-chain-") as tmp:
        run = run_chain(w, cfg, base, Path(tmp), timeout_s, filter_name)
    keep = _in_window(w, run)
    if keep.sum() < 2:
        raise ChainError(f"{w.name}: the gateway recorded {int(keep.sum())} samples in the window")
    span = float(run.t_s[keep][-1] - run.t_s[keep][0])
    link = run.link
    info_rate = float((link.get("device") or {}).get("sample_rate_hz") or 0) or None
    result = TrialResult(
        name=w.name, start_s=w.start_s, seconds=w.duration_s, config=cfg, clipped=clipped_share(w, cfg),
        chain=score_chain(w, run), refiltered=score_chain(w, run, refilter(w, run, filter_name, info_rate)),
        direct=score_direct(w, filter_name), samples=int(keep.sum()), frames_lost=int(link.get("frames_lost", 0)),
        seq_gaps=int(link.get("seq_gaps", 0)), crc_errors=int(link.get("crc_errors", 0)),
        rate_hz=float(keep.sum() - 1) / span,
        link_bytes_per_s=float(link.get("bytes_read", 0)) / float(run.t_s[-1] - run.t_s[0]), wall_s=run.wall_s)
    return result, run, w
