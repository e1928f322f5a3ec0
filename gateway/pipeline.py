"""Turns source samples into wire messages, in this order:

    calibration (offsets, scales, iron, mounting) -> filter (if the source sends raw sensors)
    [-> a second filter on the same samples, for comparison] -> tare -> Euler angles -> message

and records what came in (raw, before calibration, with the primary filter's orientation).
One Pipeline per source.

A message never holds NaN or Infinity, whatever the sample: the filters always return a finite unit
quaternion, an unusable fused quaternion or accelerometer reading holds the last orientation, and a
non-finite sensor vector is sent as null (a non-finite time as the last finite one).
"""

from __future__ import annotations

import math
from typing import Any, Callable

from .accel_norm import AccelNormWatch
from .filters import OrientationFilter, make_filter
from .quaternion import (IDENTITY, QuaternionError, angle_between_deg, from_accel, multiply, normalize, to_euler_deg,
                         yaw_rad, yaw_rotation)
from .calibration.apply import Calibration
from .outputs.csv_recording import CsvRecorder
from .sample import ImuSample, Quaternion


def _vec(v, digits: int):
    """The vector rounded for the wire; None if absent or not finite (the sum is inf or NaN then)."""
    if v is None or not math.isfinite(v[0] + v[1] + v[2]):
        return None
    return [round(v[0], digits), round(v[1], digits), round(v[2], digits)]


def _orientation_of(sample: ImuSample) -> Quaternion | None:
    """The orientation a sample without a filter run tells: its fused quaternion, else the tilt of its
    accelerometer; None if it tells none (nothing there, or nothing usable)."""
    try:
        if sample.quat is not None:
            return normalize(sample.quat)
        if sample.accel_mps2 is not None and any(sample.accel_mps2):
            return from_accel(sample.accel_mps2)  # no gyro (not found, or failing): tilt from gravity alone
    except QuaternionError:
        pass
    except ValueError:  # from_accel: a reading of zero or not finite
        pass
    return None


def _wire_q(q: Quaternion) -> dict[str, float]:
    return {"w": round(q[0], 6), "x": round(q[1], 6), "y": round(q[2], 6), "z": round(q[3], 6)}


def _message(seq: int, t_s: float, rx: float, q: Quaternion, q2: Quaternion | None, sample: ImuSample) -> dict[str, Any]:
    """A `sample` message without its health (the tare already applied to q and q2)."""
    roll, pitch, yaw = to_euler_deg(q)
    message = {
        "type": "sample",
        "seq": seq,
        "t": round(t_s, 6),
        "rx": round(rx, 6),
        "q": _wire_q(q),
        "euler_deg": {"roll": round(roll, 3), "pitch": round(pitch, 3), "yaw": round(yaw, 3)},
        "accel_mps2": _vec(sample.accel_mps2, 4),
        "gyro_radps": _vec(sample.gyro_radps, 6),
        "mag_uT": _vec(sample.mag_uT, 3),
    }
    if q2 is not None:
        message["q2"] = _wire_q(q2)
        message["angle_deg"] = round(angle_between_deg(q, q2), 3)
    return message


class Pipeline:
    def __init__(self, orientation_filter: OrientationFilter, recorder: CsvRecorder | None = None,
                 calibration: Calibration | None = None, noise: dict[str, float] | None = None) -> None:
        # the device's noise settings the filters take (filters/noise_params.py): every filter this
        # pipeline builds (a switch, a comparison) is built with them; {}: the defaults
        self.noise: dict[str, float] = dict(noise or {})
        self.filter = orientation_filter
        self.compare_filter: OrientationFilter | None = None
        self.recorder = recorder
        self.calibration = calibration  # applied before the filter (None: uncalibrated)
        self.observers: list[Callable[[ImuSample], None]] = []  # see every raw sample (calibration sessions)
        self.tare_yaw_rad = 0.0
        self.q: Quaternion = IDENTITY  # the latest orientation, before tare
        self.samples = 0
        self.next_seq = 0  # the seq of the next sample (a tare applies from there on)
        # the source's format, as its SourceFormat event (or the source at start) told the stream: True when
        # its samples carry fused quaternions, so no filter runs (the one "fused" flag; mcap_recording reads it)
        self.source_sends_fused: bool | None = False
        self._last_t_s = 0.0  # the last finite sensor time (sent in place of a non-finite one)
        self.pushed = AccelNormWatch()  # linear acceleration, whatever the filter does with it
        # the local field (norm uT, dip deg) the source knows (a simulator), used without a calibration's
        self.source_mag_reference: tuple[float, float] | None = None
        self._give_mag_reference(self.filter)

    def mag_reference(self) -> tuple[float, float] | None:
        """The field the filters start from: the calibration's (its magnetometer step measured norm and
        dip) if it calibrated the magnetometer, else the source's own; None: the filter learns it."""
        cal = self.calibration
        if cal is not None and cal.mag_hard_iron_uT is not None:
            if cal.mag_field_uT is not None and cal.mag_dip_deg is not None:
                return (cal.mag_field_uT, cal.mag_dip_deg)
            return None
        return self.source_mag_reference

    def mag_reference_origin(self) -> str | None:
        """Where `mag_reference` comes from: "calibration", "source" or None."""
        cal = self.calibration
        if cal is not None and cal.mag_hard_iron_uT is not None:
            return "calibration" if self.mag_reference() is not None else None
        return "source" if self.source_mag_reference is not None else None

    def set_source_mag_reference(self, reference: tuple[float, float] | None) -> None:
        self.source_mag_reference = reference
        self._give_mag_reference(self.filter, self.compare_filter)

    def _give_mag_reference(self, *filters: OrientationFilter | None) -> None:
        ref = self.mag_reference()
        for f in filters:
            if f is not None and ref is not None and f.mag_reference != ref:
                f.set_mag_reference(*ref)

    def set_calibration(self, calibration: Calibration | None) -> None:
        """The calibration applied from the next sample on (None: uncalibrated). Its owner is the
        stream's LiveCalibration (or the command line's file): the pipeline only applies it."""
        self.calibration = calibration
        self._give_mag_reference(self.filter, self.compare_filter)

    def set_source_format(self, fused: bool | None) -> None:
        """The source's format became known or changed (None: not known yet)."""
        self.source_sends_fused = fused

    def set_filter(self, name: str) -> None:
        """Switch the primary filter (a fresh instance: it starts from the next sample's tilt)."""
        self.filter = make_filter(name, self.noise)
        self._give_mag_reference(self.filter)

    def set_compare(self, name: str | None) -> None:
        """Run a second filter on the same samples (None: stop)."""
        self.compare_filter = None if name is None else make_filter(name, self.noise)
        self._give_mag_reference(self.compare_filter)

    def set_noise(self, noise: dict[str, float] | None) -> None:
        """Other noise settings ({} or None: the defaults): the filters running now are built afresh
        with them (from the next sample's tilt, as after a switch)."""
        self.noise = dict(noise or {})
        self.set_filter(self.filter.name)
        if self.compare_filter is not None:
            self.set_compare(self.compare_filter.name)

    def restore_filters(self, primary: OrientationFilter, compare: OrientationFilter | None = None) -> None:
        """Go on from these filter instances, whose state is the one wanted for the next sample (a
        replay's seek: the state a straight run reaches there). A comparison that is off stays off."""
        self.filter = primary
        if self.compare_filter is not None and compare is not None:
            self.compare_filter = compare

    def process(self, sample: ImuSample, rx: float) -> dict[str, Any]:
        """One sample in, one `sample` message (a dict ready for JSON) out."""
        raw = sample
        for observe in self.observers:
            observe(raw)
        cal = self.calibration
        if cal is not None:
            sample = cal.apply(sample)
        health = q2 = health2 = None
        if sample.quat is None and sample.has_raw:
            q = self.filter.update(sample.t_s, sample.gyro_radps, sample.accel_mps2, sample.mag_uT)
            # the full health goes out once a second in `stats`; `pushed` is the reading's, not the filter's
            pushed = self.pushed.update(sample.t_s, sample.accel_mps2)
            health = {**self.filter.health_flags(), "pushed": pushed}
            if self.compare_filter is not None:
                q2 = self.compare_filter.update(sample.t_s, sample.gyro_radps, sample.accel_mps2, sample.mag_uT)
                health2 = {**self.compare_filter.health_flags(), "pushed": pushed}
        else:  # fused upstream (the board, another gateway): passed on as it is; or tilt only
            q = _orientation_of(sample)  # None: nothing usable to tell the orientation by
        if q is None:
            q = self.q
        elif cal is not None:
            q = cal.orient(q)  # the mounting's heading offset
            q2 = None if q2 is None else cal.orient(q2)
        self.q = q
        if self.recorder is not None:
            self.recorder.write(raw, q)
        seq = sample.seq if sample.seq is not None else self.next_seq
        self.next_seq = seq + 1
        self.samples += 1
        if self.tare_yaw_rad:
            q = self._tared(q)
            q2 = None if q2 is None else self._tared(q2)
        if math.isfinite(sample.t_s):
            self._last_t_s = sample.t_s
        message = _message(seq, self._last_t_s, rx, q, q2, sample)
        message["health"] = health
        if q2 is not None:
            message["health2"] = health2
        return message

    def past_message(self, seq: int, sample: ImuSample, q: Quaternion, q2: Quaternion | None,
                     rx: float) -> dict[str, Any]:
        """The `sample` message of a row played before, sent in a `history` (a replay's context after
        a seek): the orientations given (a straight run's, the mounting's heading offset applied), the
        vectors calibrated as live, the heading zero applied; no health flags (they are the live
        filters'). Changes nothing (it may be built in a worker thread); `seq` from `reserve_seqs`."""
        if self.calibration is not None:
            sample = self.calibration.apply(sample)
        if self.tare_yaw_rad:
            q = self._tared(q)
            q2 = None if q2 is None else self._tared(q2)
        return _message(seq, sample.t_s if math.isfinite(sample.t_s) else self._last_t_s, rx, q, q2, sample)

    def reserve_seqs(self, n: int) -> int:
        """n seqs for messages that go out before the next sample (a replay's context): the first."""
        first = self.next_seq
        self.next_seq = first + n
        return first

    def _tared(self, q: Quaternion) -> Quaternion:
        return normalize(multiply(yaw_rotation(-self.tare_yaw_rad), q))

    def tare(self) -> float:
        """Zero the heading at the current orientation; returns the offset in degrees."""
        self.tare_yaw_rad = yaw_rad(self.q)
        return self.tare_yaw_deg

    def untare(self) -> None:
        self.tare_yaw_rad = 0.0

    @property
    def tare_yaw_deg(self) -> float:
        return math.degrees(self.tare_yaw_rad)
