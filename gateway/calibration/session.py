"""A live calibration session fed ImuSamples: gyro -> accel six positions -> mag sweep.

`CalibrationSession(steps).feed(sample)` returns a JSON-friendly progress report after every sample
(the gateway forwards it to the dashboard, throttled; the CLI draws its progress bar from it):

    {"type": "calibration", "phase": "gyro" | "accel" | "mag" | "done",
     "step": 1, "steps": 3, "progress": 0..1 (this phase), "overall": 0..1,
     "message": "what the user should do now", "done": false,
     "accel": {"faces_done": [...], "missing": [...], "next_face": "+x", "next_hint": .., ...} (accel phase),
     "mag": {"points_count": N, "gaps_pct": .., "figures": {...}, "quality": {...}|null, "hard_iron_uT": ..}
            (mag phase)}

`mag_cloud()` gives the point cloud separately (it is large: up to 600 points): {"type":
"calibration_cloud", "points_uT": [[x,y,z]...], "missing_regions": [[ux,uy,uz]...]}.
`result(base)` returns the Calibration with the finished parts set (on top of `base`, if given).
Gyro phase: done after `gyro_rest_s` (default 2 s) of detected rest. Accel phase: done with the
six faces (`accel_full`: and 3 more still poses, for the full 3x3 fit).
"""

from __future__ import annotations

from .accel_six_position import SixPositionCollector
from .mag_dip import DipSamples
from .apply import Calibration
from .errors import CalibrationError
from .gyro_offset import GyroOffsetEstimator
from .mag_ellipsoid import MagSweep

STEPS = ("gyro", "accel", "mag")
EXTRA_POSES_FOR_FULL = 3  # a full 3x3 accelerometer fit needs 9+ poses: the six faces and these


class CalibrationSession:
    def __init__(self, steps=STEPS, device: str = "unknown", nominal_rate_hz: float = 100.0,
                 gyro_rest_s: float = 2.0, accel_full: bool = False, mag_target_gaps_pct: float = 10.0) -> None:
        steps = tuple(steps)
        bad = [s for s in steps if s not in STEPS]
        if bad:
            raise CalibrationError(f"unknown calibration step {bad[0]!r}; steps: {', '.join(STEPS)}")
        self.steps = tuple(s for s in STEPS if s in steps)
        self.device = device
        self.gyro = GyroOffsetEstimator(nominal_rate_hz=nominal_rate_hz)
        self.accel = SixPositionCollector(nominal_rate_hz=nominal_rate_hz)
        self.mag = MagSweep(target_gaps_pct=mag_target_gaps_pct)
        self.dip = DipSamples()
        self.mag_dip_deg: float | None = None
        self.gyro_rest_s = gyro_rest_s
        self.accel_full = accel_full
        self._i = 0
        self.gyro_offset = None
        self.accel_fit = None
        self.mag_fit = None
        self.samples = 0

    @property
    def phase(self) -> str:
        return self.steps[self._i] if self._i < len(self.steps) else "done"

    @property
    def done(self) -> bool:
        return self._i >= len(self.steps)

    def feed(self, sample) -> dict:
        self.samples += 1
        phase = self.phase
        if phase == "gyro":
            self.gyro.update(sample)
            if "accel" in self.steps:  # the board lies still on a face meanwhile: that face counts already
                self.accel.update(sample)
            if self.gyro.at_rest and self.gyro.rest_s >= self.gyro_rest_s:
                self.gyro_offset = self.gyro.offset_radps
                self._i += 1
        elif phase == "accel":
            self.accel.update(sample)
            if self.accel.done and (not self.accel_full or len(self.accel.extra) >= EXTRA_POSES_FOR_FULL):
                self.accel_fit = self.accel.solve(full=self.accel_full)
                self._i += 1
        elif phase == "mag":
            self.mag.add(sample.mag_uT)
            self.dip.add(sample)
            if self.mag.done:
                self.mag_fit = self.mag.solve()
                self.mag_dip_deg = self.dip.dip_deg(self.mag_fit)
                self._i += 1
        return self.report()

    def finish_mag(self, require_good: bool = False):
        """Ends the sweep now with what it has (CalibrationError if the fit is impossible, or with
        `require_good`, if its quality figures fail: the sweep then goes on)."""
        if self.phase != "mag":
            raise CalibrationError("not in the magnetometer step")
        fit = self.mag.solve()
        if require_good:
            fit.require_good()
        self.mag_fit = fit
        self.mag_dip_deg = self.dip.dip_deg(fit)
        self._i += 1
        return self.mag_fit

    def phase_progress(self) -> float:
        phase = self.phase
        if phase == "gyro":
            return min(0.99, self.gyro.rest_s / self.gyro_rest_s) if self.gyro.at_rest else 0.0
        if phase == "accel":
            if self.accel_full:
                return min(0.99, (len(self.accel.faces) + min(len(self.accel.extra), EXTRA_POSES_FOR_FULL))
                           / (6 + EXTRA_POSES_FOR_FULL))
            return self.accel.progress()
        if phase == "mag":
            return self.mag.progress()
        return 1.0

    def message(self) -> str:
        phase = self.phase
        if phase == "gyro":
            return ("gyro: keep the board still" + (" (measuring)" if self.gyro.at_rest else ""))
        if phase == "accel":
            if self.accel.done and self.accel_full:
                return (f"accelerometer: now hold still in {EXTRA_POSES_FOR_FULL - len(self.accel.extra)} more "
                        "poses, tilted any way (for the full 3x3 fit)")
            return self.accel.message()
        if phase == "mag":
            return self.mag.message()
        return "calibration complete"

    def report(self) -> dict:
        p = self.phase_progress()
        out = {"type": "calibration", "phase": self.phase, "step": min(self._i + 1, len(self.steps)),
               "steps": len(self.steps), "progress": round(p, 4),
               "overall": round((self._i + (p if not self.done else 0.0)) / max(1, len(self.steps)), 4),
               "message": self.message(), "done": self.done}
        if self.phase == "accel":
            out["accel"] = self.accel.report()
        if self.phase == "mag" or (self.done and "mag" in self.steps):
            out["mag"] = self.mag.report()
        return out

    def mag_cloud(self) -> dict:
        return {"type": "calibration_cloud", "points_uT": [[round(v, 2) for v in p] for p in self.mag.points()],
                "missing_regions": [[round(v, 4) for v in p] for p in self.mag.missing_regions()]}

    def result(self, base: Calibration | None = None) -> Calibration:
        cal = base if base is not None else Calibration(device=self.device)
        if self.gyro_offset is not None:
            cal.set_gyro_offset(self.gyro_offset)
        if self.accel_fit is not None:
            cal.set_accel(self.accel_fit)
        if self.mag_fit is not None:
            cal.set_mag(self.mag_fit, dip_deg=self.mag_dip_deg)
        return cal
