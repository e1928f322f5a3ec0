"""The commands to a serial protocol board, one at a time (sans-I/O, driven by the serial reader thread).

- `DeviceLink` (one per serial source, `source.device_link`): keeps the wanted settings
  (`gateway/device/settings.py`), sends SET_ODR / SET_FS / START / STOP one at a time, and nothing
  before the board's INFO. Each is retried after ACK_TIMEOUT_S without an ACK (MAX_TRIES in all),
  then GET_INFO, and a job ends with the INFO that follows (or after INFO_TIMEOUT_S).
- Whenever a new INFO differs from what is wanted (the boot INFO after a reset or a replug, a
  sensor that appeared later with its default full scale) the settings are sent again. A value the
  board refused, or that it never acknowledged, is not sent again until the operator asks anew or
  the port reconnects.
- What the board answered becomes words: each job's results (`{"setting", "ok", "detail"}`) and the
  status notes the reader thread emits (a refusal, no answer, a sensor found after boot).
"""

from __future__ import annotations

import concurrent.futures
import threading
from dataclasses import dataclass, field
from typing import Any

from ..decoders.serial_protocol import (AckFrame, AckStatus, FrameType, InfoFrame, Target, encode_get_info,
                                   encode_set_fs, encode_set_odr, encode_start, encode_stop)
from .settings import Wanted

ACK_TIMEOUT_S = 0.5  # PROTOCOL.md: retry after ~100 ms without an ACK; a loaded host needs more
MAX_TRIES = 3
INFO_TIMEOUT_S = 1.0  # after GET_INFO's ACK, the INFO that ends a job
ACK_WORDS = {AckStatus.UNKNOWN_COMMAND: "the board does not know this command",
             AckStatus.BAD_LENGTH: "the board got a malformed command",
             AckStatus.BAD_VALUE: "the board does not support this value",
             AckStatus.SENSOR_ABSENT: "that sensor was not found on the board",
             AckStatus.BUS_ERROR: "the sensor did not accept the new configuration (I2C error)"}


def _same_gyro_fs(a: int, b: int) -> bool:
    return a == b or {a, b} == {245, 250}


def mismatches(wanted: Wanted, info: InfoFrame) -> list[str]:
    """The wanted settings the board does not have now (only those of sensors it has)."""
    out = []
    if wanted.rate_hz is not None and info.sample_rate_hz != wanted.rate_hz:
        out.append("rate_hz")
    if wanted.accel_fs_g is not None and info.has_accel and info.accel.fs_g != wanted.accel_fs_g:
        out.append("accel_fs_g")
    if wanted.gyro_fs_dps is not None and info.has_gyro and not _same_gyro_fs(info.gyro.fs_dps, wanted.gyro_fs_dps):
        out.append("gyro_fs_dps")
    if wanted.mag_fs_mgauss is not None and info.has_mag and info.mag.fs_mgauss != wanted.mag_fs_mgauss:
        out.append("mag_fs_mgauss")
    if wanted.streaming is not None and bool(info.streaming) != wanted.streaming:
        out.append("streaming")
    return out


def command_for(item: str, value) -> tuple[int, bytes, str]:
    """(command type byte, wire bytes, words) for one setting."""
    if item == "rate_hz":
        return FrameType.SET_ODR, encode_set_odr(Target.RATE, value), f"rate {value} Hz"
    if item == "accel_fs_g":
        return FrameType.SET_FS, encode_set_fs(Target.ACCEL, value), f"accelerometer ±{value} g"
    if item == "gyro_fs_dps":
        return FrameType.SET_FS, encode_set_fs(Target.GYRO, value), f"gyro ±{value} °/s"
    if item == "mag_fs_mgauss":
        return FrameType.SET_FS, encode_set_fs(Target.MAG, value), f"magnetometer ±{value / 1000:g} gauss"
    if item == "streaming":
        return ((FrameType.START, encode_start(), "start") if value else (FrameType.STOP, encode_stop(), "stop"))
    raise ValueError(item)


@dataclass
class _Step:
    item: str | None  # None: the GET_INFO that ends a job
    type_byte: int
    wire: bytes
    words: str
    value: Any = None
    tries: int = 0
    sent_at: float = 0.0


@dataclass
class _Job:
    steps: list[_Step]
    future: concurrent.futures.Future | None
    results: list[dict] = field(default_factory=list)
    awaiting_info_since: float | None = None
    done_ok: dict[str, Any] = field(default_factory=dict)  # settings the board acknowledged


class DeviceLink:
    """A serial protocol board's configuration, kept by the serial reader thread (`step`); `want` may be
    called from any thread and returns a Future of the job's outcome."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.wanted = Wanted()
        self._queue: list[_Job] = []
        self._job: _Job | None = None
        self._failed: set[tuple[str, Any]] = set()  # (item, value) refused or not acknowledged
        self._seen_info: InfoFrame | None = None
        self._last_info: InfoFrame | None = None
        self._settle = False
        self.jobs_done = 0

    # -- any thread
    def want(self, wanted: Wanted) -> concurrent.futures.Future:
        """Asks for these settings now (and after every reset). The Future gets
        {"ok": bool, "results": [{"setting", "ok", "detail"}], "info": InfoFrame | None}."""
        future: concurrent.futures.Future = concurrent.futures.Future()
        with self._lock:
            merged = {**vars(self.wanted), **wanted.given()}
            self.wanted = Wanted(**merged)
            for item in wanted.given():
                self._failed = {f for f in self._failed if f[0] != item}
            steps = [self._step(item, value) for item, value in wanted.given().items()]
            self._queue.append(_Job(steps + [self._get_info_step()], future))
        return future

    def on_reconnect(self) -> None:
        with self._lock:
            self._failed.clear()

    @property
    def busy(self) -> bool:
        return self._job is not None or bool(self._queue)

    # -- the reader thread
    def step(self, now: float, info: InfoFrame | None, acks: list[AckFrame]) -> tuple[bytes, list[str]]:
        """One turn after each read: the bytes to write and the status notes to emit."""
        notes: list[str] = []
        new_info = info is not None and info is not self._seen_info
        self._seen_info = info
        if new_info:
            notes += self._compare_infos(self._last_info, info)
            self._last_info = info
        with self._lock:
            out = bytearray()
            job = self._job
            if job is not None:
                out += self._advance(job, now, acks, new_info, info, notes)
            if self._job is None:
                if self._queue and info is not None:  # nothing goes out before the board's INFO
                    self._job = self._queue.pop(0)
                    out += self._send_current(self._job, now)
                elif new_info and not self._settle and info is not None:
                    items = [i for i in mismatches(self.wanted, info)
                             if (i, getattr(self.wanted, i)) not in self._failed]
                    if items:
                        steps = [self._step(i, getattr(self.wanted, i)) for i in items]
                        self._job = _Job(steps + [self._get_info_step()], None)
                        out += self._send_current(self._job, now)
                self._settle = False
            return bytes(out), notes

    def _step(self, item: str, value) -> _Step:
        type_byte, wire, words = command_for(item, value)
        return _Step(item, type_byte, wire, words, value)

    @staticmethod
    def _get_info_step() -> _Step:
        return _Step(None, FrameType.GET_INFO, encode_get_info(), "read INFO")

    def _send_current(self, job: _Job, now: float) -> bytes:
        step = job.steps[0]
        step.tries += 1
        step.sent_at = now
        return step.wire

    def _advance(self, job: _Job, now: float, acks: list[AckFrame], new_info: bool, info, notes) -> bytes:
        if not job.steps:  # waiting for the INFO after GET_INFO
            self._finish_if_read(job, now, info)
            return b""
        step = job.steps[0]
        ack = next((a for a in acks if a.command == step.type_byte), None)
        if ack is None:
            if now - step.sent_at < ACK_TIMEOUT_S:
                return b""
            if step.tries < MAX_TRIES:
                return self._send_current(job, now)
            detail = f"{step.words}: no answer from the board after {MAX_TRIES} tries"
            if step.item is not None:
                self._failed.add((step.item, step.value))
                job.results.append({"setting": step.item, "ok": False, "detail": detail})
            notes.append(f"device: {detail}")
            job.steps.pop(0)
        else:
            job.steps.pop(0)
            if step.item is not None:
                if ack.status == AckStatus.OK:
                    job.done_ok[step.item] = step.value
                    job.results.append({"setting": step.item, "ok": True, "detail": f"{step.words}: done"})
                else:
                    words = ACK_WORDS.get(ack.status, f"status {ack.status}")
                    self._failed.add((step.item, step.value))
                    job.results.append({"setting": step.item, "ok": False, "detail": f"{step.words}: {words}"})
                    notes.append(f"device: {step.words} refused: {words}")
        if job.steps:
            return self._send_current(job, now)
        job.awaiting_info_since = now
        self._finish_if_read(job, now, info)
        return b""

    def _finish_if_read(self, job: _Job, now: float, info) -> None:
        """The job ends with an INFO that shows what the board acknowledged (or after INFO_TIMEOUT_S)."""
        shown = info is not None and not mismatches(Wanted(**job.done_ok), info)
        if shown or now - job.awaiting_info_since > INFO_TIMEOUT_S:
            self._finish(job, info)

    def _finish(self, job: _Job, info) -> None:
        self._job = None
        self._settle = True  # this INFO closed the job: compare again from the next one on
        self.jobs_done += 1
        if job.future is not None and not job.future.done():
            job.future.set_result({"ok": all(r["ok"] for r in job.results), "results": job.results, "info": info})

    @staticmethod
    def _compare_infos(old: InfoFrame | None, new: InfoFrame) -> list[str]:
        """A sensor that was missing and now answers: said in words (the firmware searches every 3 s)."""
        if old is None:
            return []
        notes = []
        for name, was, now_ in (("accel", old.has_accel, new.has_accel), ("gyro", old.has_gyro, new.has_gyro),
                                ("mag", old.has_mag, new.has_mag)):
            if now_ and not was:
                addr = getattr(new, name).addr
                notes.append(f"{name} found at 0x{addr:02x} (it was missing at boot); it streams now")
        return notes
