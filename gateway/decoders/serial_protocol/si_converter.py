"""Counts -> SI: SAMPLE frames to ImuSample with the latest INFO's scales; seq and time widened."""

from __future__ import annotations

from ...sample import ImuSample
from ...units import RAD_PER_DEG, STANDARD_GRAVITY_M_S2, UT_PER_GAUSS
from .errors import NoInfoError
from .frames import AckFrame, Frame, InfoFrame, SampleFrame

MAG_OVERFLOW = -4096


class SampleConverter:
    """SampleFrames -> ImuSample with the scales of the latest InfoFrame.

    - accel: counts / lsb_per_g * g (`units`); gyro: counts / lsb_per_dps in rad/s;
      mag: counts / lsb_per_gauss in uT (xy and z scales). A sensor that INFO reports absent,
      or whose `*_invalid` flag is set, is None; mag is also None when `mag_stale` is set (no new
      reading) or an axis reads -4096 (overflow, counted in `mag_overflow`).
    - `seq`: the firmware's u16 widened to an unbounded int, `(seq - prev) & 0xFFFF` at a time, so
      a lost frame shows as a gap: `seq_gaps` counts gap events, `frames_lost` the missing frames.
    - `t_s`: t_us widened the same way (`& 0xFFFFFFFF`), in seconds; never goes backwards.
    - A device reset (seq goes back by more than half its range, or t_us back by more than half
      its range) is counted in `resets`; widened seq and t_s then continue from where they were
      (next seq, t + one sample period), so both stay monotonic for viewers.
    - A repeated seq (delta 0) is dropped and counted in `duplicates`.
    - Samples before any INFO: dropped (`process`, counted in `samples_without_info`, and
      `needs_info` set so the caller sends GET_INFO) or NoInfoError (`convert`).
    """

    def __init__(self) -> None:
        self.info: InfoFrame | None = None
        self.acks: list[AckFrame] = []  # the latest ACKs, newest last (bounded)
        self.samples_ok = 0
        self.samples_without_info = 0
        self.seq_gaps = 0
        self.frames_lost = 0
        self.resets = 0
        self.duplicates = 0
        self.mag_overflow = 0
        self._prev_seq: int | None = None
        self._prev_t_us = 0
        self._seq_wide = 0
        self._t_wide_us = 0
        self._set_scales(None)

    COUNTERS = ("samples_ok", "samples_without_info", "seq_gaps", "frames_lost", "resets", "duplicates",
                "mag_overflow")

    def stats(self) -> dict[str, int]:
        return {name: getattr(self, name) for name in self.COUNTERS}

    @property
    def needs_info(self) -> bool:
        return self.info is None

    def on_info(self, info: InfoFrame) -> None:
        self.info = info
        self._set_scales(info)

    def _set_scales(self, info: InfoFrame | None) -> None:
        if info is None:
            self._ka = self._kg = self._km_xy = self._km_z = None
            return
        self._ka = STANDARD_GRAVITY_M_S2 / info.accel.lsb_per_g if info.has_accel else None
        self._kg = RAD_PER_DEG / info.gyro.lsb_per_dps if info.has_gyro else None
        if info.has_mag:
            self._km_xy = UT_PER_GAUSS / info.mag.lsb_per_gauss_xy
            self._km_z = UT_PER_GAUSS / info.mag.lsb_per_gauss_z
        else:
            self._km_xy = self._km_z = None

    def convert(self, frame: SampleFrame) -> ImuSample | None:
        """One SAMPLE -> ImuSample (None for a duplicate). Raises NoInfoError before any INFO."""
        if self.info is None:
            raise NoInfoError("no INFO frame yet: the scales are unknown (send GET_INFO)")
        if self._prev_seq is None:
            self._seq_wide = frame.seq
            self._t_wide_us = frame.t_us
        else:
            d_seq = (frame.seq - self._prev_seq) & 0xFFFF
            d_t = (frame.t_us - self._prev_t_us) & 0xFFFFFFFF
            if d_seq >= 0x8000 or d_t >= 0x80000000:
                self.resets += 1
                self._seq_wide += 1
                rate = self.info.sample_rate_hz or 1
                self._t_wide_us += max(1, round(1e6 / rate))
            elif d_seq == 0:
                self.duplicates += 1
                return None
            else:
                if d_seq > 1:
                    self.seq_gaps += 1
                    self.frames_lost += d_seq - 1
                self._seq_wide += d_seq
                self._t_wide_us += d_t
        self._prev_seq = frame.seq
        self._prev_t_us = frame.t_us
        flags = frame.flags
        ka, kg = self._ka, self._kg
        accel = gyro = mag = None
        if ka is not None and not flags & 0x01:
            ax, ay, az = frame.accel
            accel = (ax * ka, ay * ka, az * ka)
        if kg is not None and not flags & 0x02:
            gx, gy, gz = frame.gyro
            gyro = (gx * kg, gy * kg, gz * kg)
        if self._km_xy is not None and not flags & 0x0C:
            mx, my, mz = frame.mag
            if MAG_OVERFLOW in frame.mag:
                self.mag_overflow += 1
            else:
                mag = (mx * self._km_xy, my * self._km_xy, mz * self._km_z)
        self.samples_ok += 1
        return ImuSample(t_s=self._t_wide_us / 1e6, accel_mps2=accel, gyro_radps=gyro, mag_uT=mag,
                         seq=self._seq_wide)

    def process(self, frames: list[Frame]) -> list[ImuSample]:
        """INFO updates the scales, ACKs are kept in `acks`, SAMPLEs convert. Never raises."""
        out: list[ImuSample] = []
        for frame in frames:
            if isinstance(frame, SampleFrame):
                if self.info is None:
                    self.samples_without_info += 1
                    continue
                sample = self.convert(frame)
                if sample is not None:
                    out.append(sample)
            elif isinstance(frame, InfoFrame):
                self.on_info(frame)
            elif isinstance(frame, AckFrame):
                self.acks.append(frame)
                del self.acks[:-16]
        return out
