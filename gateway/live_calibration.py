"""Calibration inside the running gateway: the device's stored calibration (applied by the
pipeline before the filter) and a live calibration session driven from the dashboard.

Viewer -> gateway: `{"type": "calibrate", "action": "start", "step": "gyro"|"accel"|"mag"}`,
`{"action": "finish"}` (end the magnetometer sweep with what it has), `{"action": "cancel"}`,
`{"action": "save"}` (store the finished parts in the device's file and apply them from then on).
Gateway -> viewers: `{"type": "calibration", "state": "idle"|"running"|"done"|"failed", "step", "progress",
"message", "quality", "summary", ["points", "missing", "radius_uT"]}` at most 10 a second; during the
magnetometer step the point cloud (corrected readings, uT, <= 600) and the directions still missing
(unit vectors) come along at most twice a second.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable

from .calibration import store
from .calibration.apply import Calibration
from .calibration.errors import CalibrationError
from .calibration.session import STEPS, CalibrationSession
from .sample import ImuSample

STATUS_INTERVAL_S = 0.1
CLOUD_INTERVAL_S = 0.5


def wire_summary(cal: Calibration | None) -> dict[str, Any] | None:
    """The calibration state as the dashboard shows it (None: uncalibrated)."""
    if cal is None:
        return None
    q = cal.mag_quality or {}
    return {
        "device": cal.device, "created_unix_s": cal.created_unix_s,
        "gyro": cal.gyro_offset_radps is not None, "accel": cal.accel_offset_mps2 is not None,
        "mag": cal.mag_hard_iron_uT is not None, "mounting": cal.alignment,
        "heading_offset_deg": cal.heading_offset_deg,
        "mag_quality": None if not q else {k: q.get(k) for k in ("gaps_pct", "fit_error_pct", "spread_pct", "field_uT")},
    }


class LiveCalibration:
    def __init__(self, device: str, path: Path | None, calibration: Calibration | None,
                 publish: Callable[[dict], None]) -> None:
        self.device = device
        self.path = path  # where `save` writes; None: the device's file in the store directory
        self.calibration = calibration
        self.publish = publish
        self.session: CalibrationSession | None = None
        self.state = "idle"
        self.error: str | None = None
        self._last_status = self._last_cloud = 0.0

    @classmethod
    def load(cls, device: str, path: Path | None, publish) -> "LiveCalibration":
        """The device's calibration from its file (an explicit path must exist and be valid)."""
        cal = store.load(path, device=None) if path is not None and path.exists() else (
            None if path is not None else store.load_device(device))
        return cls(device, path, cal, publish)

    # -- the pipeline side: every raw sample ----------------------------------------------------
    def observe(self, raw: ImuSample) -> None:
        if self.session is None or self.state != "running" or not raw.has_raw:
            return
        try:
            status = self.session.feed(self._session_view.apply(raw))
        except CalibrationError as exc:
            return self._fail(str(exc))
        now = time.monotonic()
        if self.session.done:
            self.state = "done"
            self.publish(self.message(status))
        elif now - self._last_status >= STATUS_INTERVAL_S:
            self._last_status = now
            cloud = status.get("phase") == "mag" and now - self._last_cloud >= CLOUD_INTERVAL_S
            if cloud:
                self._last_cloud = now
            self.publish(self.message(status, cloud=cloud))

    # -- the viewer side ----------------------------------------------------------------------
    def handle(self, request: dict) -> dict[str, Any]:
        """One `calibrate` request -> the reply (ack or error). Never raises."""
        action = request.get("action")
        if action == "start":
            step = request.get("step")
            steps = STEPS if step in (None, "all") else (step,)
            if not all(s in STEPS for s in steps):
                return _error(f"unknown calibration step {str(step)[:20]!r}; steps: {', '.join(STEPS)}, all")
            # The session sees the board-frame readings with the other parts' corrections applied (not
            # the old correction of the part it calibrates, not the mounting); the result goes on top
            # of the current calibration, mounting included.
            self._base = self._copy_without(steps)
            self._session_view = self._copy_without(steps)
            self._session_view.set_mounting("+x+y+z", 0.0)
            self.session = CalibrationSession(steps, device=self.device)
            self.state, self.error = "running", None
            self.publish(self.message(self.session.status()))
            return {"type": "ack", "request": "calibrate", "action": "start", "steps": list(steps)}
        if action == "finish":
            if self.session is None or self.session.phase != "mag":
                return _error("no magnetometer sweep is running")
            try:
                self.session.finish_mag()
            except CalibrationError as exc:
                self._fail(str(exc))
                return _error(str(exc))
            self.state = "done" if self.session.done else "running"
            self.publish(self.message(self.session.status()))
            return {"type": "ack", "request": "calibrate", "action": "finish"}
        if action == "cancel":
            self.session, self.state = None, "idle"
            self.publish(self.message(None))
            return {"type": "ack", "request": "calibrate", "action": "cancel"}
        if action == "save":
            if self.session is None or not self.session.done:
                return _error("nothing to save: no calibration session has finished")
            cal = self.session.result(self._base)
            try:
                saved_to = store.save(cal, path=self.path) if self.path else store.save(cal)
            except (CalibrationError, OSError) as exc:
                return _error(f"could not save the calibration: {exc}")
            self.calibration, self.session, self.state = cal, None, "idle"
            self.publish(self.message(None))
            return {"type": "ack", "request": "calibrate", "action": "save", "path": str(saved_to)}
        return _error('calibrate needs "action": start, finish, cancel or save')

    def message(self, status: dict | None, cloud: bool = False) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "calibration", "state": self.state, "step": None, "progress": 0.0,
                               "message": self.error or "", "quality": None,
                               "summary": wire_summary(self.calibration)}
        if status is not None:
            out.update(step=status.get("phase"), progress=status.get("progress", 0.0),
                       message=status.get("message", ""))
            mag = status.get("mag") or {}
            out["quality"] = mag.get("quality") or (status.get("accel") or {}).get("quality")
        if self.state == "done":
            out["progress"] = 1.0
        if cloud and self.session is not None:
            sweep = self.session.mag
            out["points"] = [[round(v, 2) for v in p] for p in sweep.corrected_points()]
            out["missing"] = [[round(v, 4) for v in p] for p in sweep.missing_regions()]
            fit = sweep.fit
            out["radius_uT"] = None if fit is None else round(fit.field_uT, 2)
        return out

    def _copy_without(self, steps) -> Calibration:
        cal = Calibration.from_json(self.calibration.to_json()) if self.calibration else Calibration(device=self.device)
        for step in steps:
            _clear_part(cal, step)
        return cal

    def _fail(self, reason: str) -> None:
        self.state, self.error = "failed", reason
        self.publish(self.message(None))


def _clear_part(cal: Calibration, step: str) -> None:
    if step == "gyro":
        cal.gyro_offset_radps = None
    elif step == "accel":
        cal.accel_offset_mps2 = cal.accel_scale = cal.accel_matrix = None
    elif step == "mag":
        cal.mag_hard_iron_uT = cal.mag_soft_iron = cal.mag_field_uT = None
    cal._compile()


def _error(detail: str) -> dict[str, Any]:
    return {"type": "error", "error": "calibration", "detail": detail}
