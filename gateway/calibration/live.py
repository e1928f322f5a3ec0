"""Calibration inside the running gateway: the device's stored calibration (applied by the
pipeline before the filter) and a live calibration session driven from the dashboard.

Every step that finishes is kept (`finished`) until the user saves or discards it: cancelling
the next step, or starting another, loses nothing. A finished step is applied to this run at once
(on top of the stored calibration; the config says so); `save` writes it for the next runs;
`discard` drops the unsaved results and goes back to the stored calibration.

Viewer -> gateway: `{"type": "calibrate", "action": "start", "step": "gyro"|"accel"|"mag"|"all"}`,
`{"action": "finish"}` (end the magnetometer sweep now: refused, with what to do, while its
figures fail; the sweep then goes on), `{"action": "cancel"}` (stop the running step),
`{"action": "save"}`, `{"action": "discard"}`, `{"action": "status"}` (broadcast the state now: a
page that opens its panel learns the unsaved results and the steps this source cannot do).

Gateway -> viewers, at most 10 a second:
`{"type": "calibration", "state": "idle"|"running"|"done"|"failed", "step": "gyro"|"accel"|"mag"|null,
"progress": 0..1, "message": "what to do now / what happened", "quality": {..}|null, "summary": {..}|null,
"results": {"gyro": {"offset_radps": [3]}|null, "accel": {"offset_mps2": [3], "scale": [3], "quality": {..}}|null,
"mag": {"hard_iron_uT": [3], "soft_iron": 3x3, "field_uT": B, "quality": {..}}|null},
"saved_path": str|null, "unavailable": {step: reason}}`.
`step` is the running step (null when none runs); `results` are the finished, unsaved steps;
`saved_path` is the file the last save wrote; `unavailable` names the steps this source cannot do
(they still start, and their message says so).
During the accelerometer step, `"accel": {"faces_done": [..], "missing": [..], "next_face", "next_hint",
"current_face" (still on it), "on_face" (on it now, still or not)}`. During the magnetometer step `quality` is the sweep's live figures (`gaps_pct`,
`spread_pct`, `wobble_pct`, `fit_error_pct`, `field_uT`), `missing` the unit vectors of the regions
not yet covered (the same set as `gaps_pct`: 64 % gaps are 64 vectors), and, at most twice a
second, `points` (the kept readings through the current model, uT, centred on `hard_iron_uT`:
<= 600), `hard_iron_uT` (the current centre estimate) and `field_uT` (the radius of the sphere
the points lie on).
"""

from __future__ import annotations

import time
from collections import deque
from pathlib import Path
from typing import Any, Callable

from ..serve import wire
from . import store
from .apply import Calibration
from .errors import CalibrationError
from .session import STEPS, CalibrationSession
from ..sample import ImuSample
from ..stream_feature import StreamFeature

STATUS_INTERVAL_S = 0.1
CLOUD_INTERVAL_S = 0.5
STEP_WORDS = {"gyro": "gyro", "accel": "accelerometer", "mag": "magnetometer"}
CALIBRATE_SCENARIO = "calibrate"
RECENT_S = 1.2  # a step starts with this much of what came before: a board already still counts at once


def wire_summary(cal: Calibration | None) -> dict[str, Any] | None:
    """The calibration state as the dashboard shows it (None: uncalibrated)."""
    if cal is None:
        return None
    q = cal.mag_quality or {}
    return {
        "device": cal.device, "created_unix_s": cal.created_unix_s,
        "gyro": cal.gyro_offset_radps is not None, "accel": cal.accel_offset_mps2 is not None,
        "mag": cal.mag_hard_iron_uT is not None, "mounting": cal.alignment,
        "heading_offset_deg": cal.heading_offset_deg, "dip_deg": cal.mag_dip_deg,
        "mag_quality": None if not q else {k: q.get(k) for k in ("gaps_pct", "fit_error_pct", "spread_pct", "field_uT")},
    }


def steps_unavailable(source) -> dict[str, str]:
    """The steps a source cannot do, with the reason in words: the simulator's scenarios other
    than `calibrate` never hold the six faces or sweep every orientation (and their magnetometer
    has no iron to find)."""
    scenario = None if source is None else source.simulated_scenario
    if scenario is None or scenario == CALIBRATE_SCENARIO:
        return {}
    spec = f"{source.kind}:{CALIBRATE_SCENARIO}"
    return {
        "accel": f"needs a real board (or --source {spec}): the simulator's {scenario} scenario never "
                 "holds the six faces still",
        "mag": f"needs a real board (or --source {spec}): the simulator's {scenario} scenario never turns "
               "through every orientation",
    }


def result_json(step: str, result) -> dict[str, Any]:
    """A finished step's result as the dashboard shows it."""
    if step == "gyro":
        return {"offset_radps": [float(v) for v in result]}
    return result.to_json()


class LiveCalibration:
    def __init__(self, device: str, path: Path | None, calibration: Calibration | None,
                 publish: Callable[[dict], None], unavailable: dict[str, str] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.device = device
        self.path = path  # where `save` writes; None: the device's file in the store directory
        self.calibration = calibration  # the stored one (or the last saved)
        self.adopted = ""  # how a file saved under the port's name became this board's (store.adopt)
        self.applied = True  # False: "none for this run" (the stored one stays on disk, unused)
        self.on_applied: Callable[[], None] | None = None  # told when what the pipeline applies changes
        self._applied: Calibration | None = calibration
        self.publish = publish
        self.unavailable = dict(unavailable or {})
        self.session: CalibrationSession | None = None
        self._harvested: set[str] = set()  # the running session's steps already moved into `finished`
        self.finished: dict[str, Any] = {}  # step -> result (gyro offset, AccelFit, MagFit), not saved yet
        self.finished_mag_dip_deg: float | None = None  # the finished sweep's field dip (mag_dip.py)
        self.saved_path: str | None = None
        self.state = "idle"
        self.note = ""  # what just happened (a step finished, a finish refused, a save): shown as the message
        self.clock = clock  # paces the broadcasts (tests feed faster than real time)
        self._last_status = self._last_cloud = -1e9
        self._recent: deque[ImuSample] = deque()  # the last RECENT_S of raw samples, while no step runs
        self.source = None  # the source, for its board's INFO (the sensors' ids: store.chips_of)
        self._seen_info = None
        self._seen_board: str | None = None  # the source's board identity last seen
        self._other_board = False  # not applied because another board came up on the port
        self._checked_chips: str | None = None  # the sensors last checked against the calibration
        self.say: Callable[[str], None] | None = None  # a line for the console (the command line's)

    @classmethod
    def load(cls, device: str, path: Path | None, publish, source=None) -> "LiveCalibration":
        """The device's calibration from its file (an explicit path must exist and be valid)."""
        cal = store.load(path, device=None) if path is not None and path.exists() else (
            None if path is not None else store.load_device(device))
        adopted = ""
        if cal is None and path is None and source is not None and device == source.device_name():
            for former in source.former_device_names():  # a file from before boards had their USB id
                found = store.adopt(former, device)
                if found is not None:
                    cal, adopted = found
                    break
        live = cls(device, path, cal, publish, steps_unavailable(source))
        live.adopted, live.source = adopted, source
        return live

    def applied_calibration(self) -> Calibration | None:
        """What the pipeline applies: the stored calibration with the finished steps on top (a step
        that finishes is used at once; save keeps it for the next runs), unless the user chose none
        for this run."""
        return self._applied if self.applied else None

    def _refresh_applied(self) -> None:
        self._applied = self._with_finished(self._copy_without(())) if self.finished else self.calibration
        if self.on_applied is not None:
            self.on_applied()

    def describe(self) -> str:
        """One line for the console: whose calibration is applied, from when, what it covers."""
        cal = self.applied_calibration()
        name = self.source.board_name() if self.source is not None else None
        whose = f"{self.device!r}" + (f" ({name})" if name and self.device == self.source.device_name() else "")
        if cal is None:
            return f"calibration of device {whose}: none (uncalibrated)"
        when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(cal.created_unix_s))
        return (f"calibration of device {whose} (saved {when}): "
                f"{', '.join(cal.parts) if cal.parts else 'nothing'}" + (f"; {self.adopted}" if self.adopted else ""))

    # -- the pipeline side: every raw sample ----------------------------------------------------
    def observe(self, raw: ImuSample) -> None:
        if self.source is not None:
            board = self.source.board_identity()
            if board != self._seen_board:  # a replug: the same board, or another one on the port
                self._seen_board = board
                self._board_changed(board)
            info = self.source.device_info()
            if info is not self._seen_info:  # a (new) INFO: the board said which sensors it has
                self._seen_info = info
                if info is not None:
                    self._check_board(store.chips_of(info))
        if not raw.has_raw:
            return
        if self.session is None or self.state != "running":
            recent = self._recent
            if recent and not recent[-1].t_s <= raw.t_s <= recent[-1].t_s + RECENT_S:
                recent.clear()  # time went back (a replay seek, a restarted board) or jumped: start again
            recent.append(raw)
            while raw.t_s - recent[0].t_s > RECENT_S:
                recent.popleft()
            return
        step = self.session.phase
        try:
            status = self.session.feed(self._session_view.apply(raw))
        except CalibrationError as exc:
            return self._fail(f"{STEP_WORDS.get(step, step)} step failed: {exc}")
        now = self.clock()
        if self._harvest():
            self._after_step()
            self.publish(self.message(self.session.report() if self.session else None, cloud=False))
        elif now - self._last_status >= STATUS_INTERVAL_S:
            self._last_status = now
            cloud = status.get("phase") == "mag" and now - self._last_cloud >= CLOUD_INTERVAL_S
            if cloud:
                self._last_cloud = now
            self.publish(self.message(status, cloud=cloud))

    def _check_board(self, chips: str) -> None:
        """A calibration made on a board with other sensors is not this board's: not applied (the file
        stays; `use` `saved` applies it all the same)."""
        cal = self.calibration
        checked, self._checked_chips = self._checked_chips, chips
        if cal is None or cal.chips is None or cal.chips == chips or not self.applied or checked == chips:
            return  # (the same board again, after every INFO: what the user chose since stands)
        self.applied = False
        self._refresh_applied()
        self.note = (f"the saved calibration of device {self.device!r} was made on a board with other sensors "
                     f"({cal.chips}; this board: {chips}): not applied to this run; calibrate this board")
        if self.say is not None:
            self.say(f"calibration: {self.note}")
        self.publish(self.message(self.session.report() if self.session else None))

    def _board_changed(self, board: str | None) -> None:
        """This device is a board's USB identity (`usb-...`): another board on the port does not get its
        calibration; the board coming back gets it again."""
        if board is None or not self.device.startswith("usb-"):
            return
        if board != self.device and self.applied and self.calibration is not None:
            self.applied, self._other_board = False, True
            self.note = (f"another board ({board}) is on the port: the calibration of {self.device!r} is not "
                         "applied to it")
        elif board == self.device and self._other_board:
            self.applied, self._other_board = True, False
            self.note = f"board {self.device!r} is back: its calibration is applied again"
        else:
            return
        self._refresh_applied()
        if self.say is not None:
            self.say(f"calibration: {self.note}")
        self.publish(self.message(self.session.report() if self.session else None))

    def _board_chips(self) -> str | None:
        info = self.source.device_info() if self.source is not None else None
        return None if info is None else store.chips_of(info)

    def _harvest(self) -> bool:
        """Moves the steps the session has just finished into `finished`; True if there was one."""
        got = []
        for step, result in (("gyro", self.session.gyro_offset), ("accel", self.session.accel_fit),
                             ("mag", self.session.mag_fit)):
            if result is not None and step in self.session.steps and step not in self._harvested:
                self._harvested.add(step)
                self.finished[step] = result
                if step == "mag":
                    self.finished_mag_dip_deg = self.session.mag_dip_deg
                got.append(step)
        if got:
            self.note = f"{', '.join(STEP_WORDS[s] for s in got)} finished"
            self.applied = True  # what was just made is what this run uses
            self._refresh_applied()
        return bool(got)

    def _after_step(self) -> None:
        if self.session.done:
            self.state, self.session = "done", None
            self.note += f": {_finished_words(self.finished)} applied to this run; save to keep them, or discard"
        else:
            self.note += f"; now the {STEP_WORDS[self.session.phase]} step"

    # -- the viewer side ----------------------------------------------------------------------
    def handle(self, request: dict) -> dict[str, Any]:
        """One `calibrate` request -> the reply (ack or error). Never raises."""
        action = request.get("action")
        if action == "start":
            return self._start(request.get("step"))
        if action == "finish":
            return self._finish()
        if action == "cancel":
            was = self.session.phase if self.session is not None else None
            self.session, self.state = None, "idle"
            kept = f"; kept (not saved yet): {_finished_words(self.finished)}" if self.finished else ""
            self.note = (f"{STEP_WORDS.get(was, was)} step cancelled" if was else "nothing was running") + kept
            self.publish(self.message(None))
            return wire.ack("calibrate", action="cancel")
        if action == "discard":
            dropped = _finished_words(self.finished) if self.finished else None
            self.finished = {}
            if self.session is None:
                self.state = "idle"
            self.note = f"discarded: {dropped} (nothing saved)" if dropped else "nothing to discard"
            if dropped:
                self._refresh_applied()
            self.publish(self.message(self.session.report() if self.session else None))
            return wire.ack("calibrate", action="discard")
        if action == "save":
            return self._save()
        if action == "use":
            return self._use(request.get("calibration"))
        if action == "status":  # a page that just opened its panel: the state now, to every viewer
            running = self.session is not None and self.state == "running"
            self.publish(self.message(self.session.report() if running else None))
            return wire.ack("calibrate", action="status")
        return _error('calibrate needs "action": start, finish, cancel, save, discard, use or status')

    def _use(self, which) -> dict[str, Any]:
        """`use` `none` (this run goes uncalibrated; the file stays) or `saved` (the stored one again)."""
        if which not in ("none", "saved"):
            return _error('calibrate "use" needs "calibration": "none" or "saved"')
        if which == "saved" and self.calibration is None:
            return _error(f"no saved calibration of device {self.device!r} to use")
        self.applied = which == "saved"
        self._refresh_applied()
        self.note = ("using the saved calibration again" if self.applied
                     else "no calibration for this run (the saved one is kept)")
        self.publish(self.message(self.session.status() if self.session else None))
        return wire.ack("calibrate", action="use", calibration=which)

    def _start(self, step) -> dict[str, Any]:
        steps = STEPS if step in (None, "all") else (step,)
        if not all(s in STEPS for s in steps):
            return _error(f"unknown calibration step {str(step)[:20]!r}; steps: {', '.join(STEPS)}, all")
        # The session sees the board-frame readings with the other parts' corrections applied (the
        # stored ones and the finished, unsaved ones; not the old correction of the part it
        # calibrates, not the mounting).
        view = self._with_finished(self._copy_without(()))
        for s in steps:
            _clear_part(view, s)
        view.set_mounting("+x+y+z", 0.0)
        self._session_view = view
        self.session = CalibrationSession(steps, device=self.device)
        self._harvested = set()
        self.state, self.saved_path = "running", None
        try:  # what came just before: the board lying still on a face when the step starts counts at once
            for raw in self._recent:
                self.session.feed(view.apply(raw))
        except CalibrationError:
            pass  # (a broken sample in the past: the live samples will say it again)
        self._recent.clear()  # (1.2 s finishes no step: the next live sample harvests as ever)
        # a step this source cannot do still starts (nothing is lost by trying), but says so plainly
        self.note = "; ".join(f"{STEP_WORDS[s]} {self.unavailable[s]}" for s in steps if s in self.unavailable)
        self.publish(self.message(self.session.report()))
        return wire.ack("calibrate", action="start", steps=list(steps))

    def _finish(self) -> dict[str, Any]:
        if self.session is None or self.session.phase != "mag":
            return _error("no magnetometer sweep is running")
        try:
            self.session.finish_mag(require_good=True)
        except CalibrationError as exc:
            self.note = f"cannot finish yet: {exc}"
            self.publish(self.message(self.session.report(), cloud=True))
            return _error(str(exc))
        self._harvest()
        self._after_step()
        self.publish(self.message(None))
        return wire.ack("calibrate", action="finish")

    def _save(self) -> dict[str, Any]:
        if not self.finished:
            return _error("nothing to save: no calibration step has finished since the last save")
        cal = self._with_finished(self._copy_without(()))
        cal.chips = self._board_chips() or cal.chips  # the board it was made on (unknown: as it was)
        try:
            saved_to = store.save(cal, path=self.path) if self.path else store.save(cal)
        except (CalibrationError, OSError) as exc:
            return _error(f"could not save the calibration: {exc}")
        words = _finished_words(self.finished)
        self.calibration, self.finished, self.saved_path = cal, {}, str(saved_to)
        self.applied = True  # what was just made is what this run uses
        self._refresh_applied()
        if self.session is None:
            self.state = "idle"
        self.note = f"saved {words} to {saved_to}"
        self.publish(self.message(self.session.report() if self.session else None))
        return wire.ack("calibrate", action="save", path=str(saved_to))

    def message(self, status: dict | None, cloud: bool = False) -> dict[str, Any]:
        running = self.state == "running" and self.session is not None
        out = wire.calibration(
            state=self.state, step=None, progress=1.0 if self.state == "done" else 0.0, message=self.note,
            quality=None, summary=wire_summary(self.applied_calibration()),
            results={s: (result_json(s, self.finished[s]) if s in self.finished else None) for s in STEPS},
            saved_path=self.saved_path, unavailable=self.unavailable)
        out["applied"], out["stored"] = self.applied, wire_summary(self.calibration)
        if running and status is not None:
            phase = status.get("phase")
            out.update(step=phase, progress=status.get("progress", 0.0))
            live = status.get("message", "")
            out["message"] = f"{self.note}. {live}" if self.note else live
            if phase == "accel":
                out["accel"] = {k: status["accel"].get(k) for k in
                                ("faces_done", "missing", "next_face", "next_hint", "current_face", "on_face")}
            if phase == "mag":
                sweep = self.session.mag
                out["quality"] = sweep.figures()
                # the regions not covered come with every message (<= 100 short vectors), so the
                # picture and the gap figure are always the same set
                out["missing"] = [[round(v, 4) for v in p] for p in sweep.missing_regions()]
                if cloud:
                    out["points"] = [[round(v, 2) for v in p] for p in sweep.corrected_points()]
                    out["hard_iron_uT"] = [round(v, 2) for v in sweep.centre_uT()]
                    field = out["quality"].get("field_uT")
                    out["field_uT"] = None if field is None else round(field, 2)
        return out

    def _copy_without(self, steps) -> Calibration:
        cal = Calibration.from_json(self.calibration.to_json()) if self.calibration else Calibration(device=self.device)
        for step in steps:
            _clear_part(cal, step)
        return cal

    def _with_finished(self, cal: Calibration) -> Calibration:
        if self.finished:
            cal.created_unix_s = time.time()  # (made now: the stored parts under it are older)
        if "gyro" in self.finished:
            cal.set_gyro_offset(self.finished["gyro"])
        if "accel" in self.finished:
            cal.set_accel(self.finished["accel"])
        if "mag" in self.finished:
            cal.set_mag(self.finished["mag"], dip_deg=self.finished_mag_dip_deg)
        return cal

    def _fail(self, reason: str) -> None:
        self.session, self.state = None, "failed"
        kept = f" (kept, not saved yet: {_finished_words(self.finished)})" if self.finished else ""
        self.note = reason + kept
        self.publish(self.message(None))


def _finished_words(finished: dict) -> str:
    return ", ".join(STEP_WORDS[s] for s in STEPS if s in finished)


def _clear_part(cal: Calibration, step: str) -> None:
    if step == "gyro":
        cal.gyro_offset_radps = None
    elif step == "accel":
        cal.accel_offset_mps2 = cal.accel_scale = cal.accel_matrix = None
    elif step == "mag":
        cal.mag_hard_iron_uT = cal.mag_soft_iron = cal.mag_field_uT = cal.mag_dip_deg = None
    cal._compile()


def _error(detail: str) -> dict[str, Any]:
    return wire.error("calibration", detail)


class CalibrationControl(StreamFeature):
    """A stream's calibration as a feature: the stored calibration applied by its pipeline, the
    live session fed every raw sample, and the `calibrate` control. Without a LiveCalibration
    (`live=None`) the control answers that this gateway runs without calibration."""

    name = "calibration"

    def __init__(self, stream, live: LiveCalibration | None) -> None:
        self.stream, self.live = stream, live
        if live is not None:
            stream.pipeline.set_calibration(live.applied_calibration())
            stream.pipeline.observers.append(live.observe)
            live.on_applied = self._applied_changed

    def _applied_changed(self) -> None:
        """A step finished, or save / discard / use: the pipeline applies it from the next sample on,
        and viewers learn it (config)."""
        self.stream.pipeline.set_calibration(self.live.applied_calibration())
        self.stream.publish_config()

    @property
    def device(self) -> str | None:
        """The device whose calibration file this stream uses (None: uncalibrated)."""
        return None if self.live is None else self.live.device

    def controls(self):
        return {"calibrate": self.handle}

    def source_replaced(self, source) -> None:
        """A replay, or live again: the board checks (INFO, USB identity) follow the new source."""
        if self.live is not None:
            self.live.source, self.live._seen_info, self.live._seen_board = source, None, None

    def handle(self, request: dict[str, Any]) -> dict[str, Any]:
        if self.live is None:
            return wire.error("calibration", "this gateway runs without calibration")
        return self.live.handle(request)
