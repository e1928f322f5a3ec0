"""An MCAP's IMU topic a block of rows at a time, in bounded memory (`export` of an hour to CSV):
the same rows and notes as `mcap_reader.read_imu`, without holding the topic whole.

Two walks through the file. The first keeps no rows: it counts each channel's messages and checks
that the file needs nothing global (log times in order, header stamps set and never going back,
the magnetometer's times in order, our `/imuscope` times one per IMU row or not used). If it does
(chunks out of order, stamps going back or left at zero: a foreign file's oddities, which tend to
come in small files), the topic is read whole by `read_imu` and handed out in blocks. Otherwise
the second walk hands out each chunk's rows as soon as nothing later can change them: a row waits
for its `/imuscope` time and for the first magnetometer reading after it (a reading goes to the
first row at or after it). Every error is the reader's, raised by the first walk before a row goes out.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from .mcap_fixed import info_times
from .mcap_reader import (BLOCK_ROWS, IMU_SHAPE, MAG_SHAPE, _closest_topic, _fixed_layout, _microtesla,
                          _standard_shape, _Walker, read_imu, refused_rows)

STREAM_ROWS = 1 << 16  # the second walk's tables start this large (a few chunks' rows)


def imu_blocks(path: str | os.PathLike, topic: str | None = None,
               on_notes: Callable[[list[str]], None] | None = None) -> Iterator[np.ndarray]:
    """The IMU topic's rows (as `read_imu`: log-time order, refused rows left out) as k x 14 blocks
    (t, a, g, m, q); its notes go to `on_notes` after the last block. Raises McapReadError."""
    path = Path(path)
    stream = imu_stream(path, topic)
    if stream is None:
        imu = read_imu(path, topic)
        for lo in range(0, len(imu), BLOCK_ROWS):
            hi = lo + BLOCK_ROWS
            yield np.column_stack([imu.t_s[lo:hi], imu.accel_mps2[lo:hi], imu.gyro_radps[lo:hi],
                                   imu.mag_uT[lo:hi], imu.quat[lo:hi]])
        if on_notes is not None:
            on_notes(list(imu.notes))
        return
    yield from stream.blocks()
    if on_notes is not None:
        on_notes(stream.notes())


def imu_stream(path: str | os.PathLike, topic: str | None = None, batch_bytes: int = 0) -> "_Stream | None":
    """The second walk, ready (`blocks()` the rows, then `notes()`; `ours`, `imu_total` the topic's
    messages), after the first; None when the file needs the whole-file read."""
    plan = _survey(Path(path), topic, batch_bytes)
    if plan is None:
        return None
    stream = _Stream(Path(path), *plan)
    stream.batch_bytes = batch_bytes
    return stream


class _Survey(_Walker):
    """The first walk: per channel, how many rows, whether its times are in order (no row kept)."""

    def __init__(self, path: Path, want: str | None, batch_bytes: int = 0) -> None:
        super().__init__(path, want=want, max_rows=None)
        self.batch_bytes = batch_bytes  # as the second walk's
        self.facts: dict[int, dict] = {}

    def _take(self, ch, buf: bytes, starts=None, ends=None, log=None) -> None:
        """The stamps alone where the standard layout gives them (every message of the chunk), else
        the reader's whole decoding (and its errors)."""
        if starts is None:
            if not ch.starts:
                return
            starts, ends = np.array(ch.starts, dtype=np.int64), np.array(ch.ends, dtype=np.int64)
            log = np.array(ch.log, dtype=np.uint64)
            ch.starts, ch.ends, ch.log = [], [], []
        if ch.kind == "info":  # (only how many: the second walk parses them)
            ch.times.append(info_times(buf, starts, ends, parse=False))
            return
        if ch.kind in ("imu", "mag"):
            width = 37 if ch.kind == "imu" else 12
            if ch.standard is None:
                ch.standard = _standard_shape(ch, IMU_SHAPE if width == 37 else MAG_SHAPE)
            if ch.standard:
                stamp = np.empty(len(starts))
                if _fixed_layout(buf, starts, ends, width, None, stamp).all():
                    self._append(ch, stamp[:, None], log.astype(np.int64))
                    return
        super()._take(ch, buf, starts, ends, log)

    def _append(self, ch, rows: np.ndarray, log: np.ndarray) -> None:
        fact = self.facts.setdefault(ch.id, {"count": 0, "log": None, "stamp": None, "stamped": False,
                                             "log_ordered": True, "stamp_ordered": True})
        fact["count"] += len(rows)
        ch.count += len(rows)
        stamps = rows[:, 0]
        for key, values in (("log", log), ("stamp", stamps)):
            if len(values):
                last = fact[key]
                ordered = bool((values[1:] >= values[:-1]).all()) and (last is None or values[0] >= last)
                fact[f"{key}_ordered"] &= ordered
                fact[key] = values[-1]
        fact["stamped"] |= bool(stamps.any())

    def survey(self) -> None:
        with self._open() as f:
            for _ in self._walk_steps(f, stop_when=lambda: False):
                for ch in self.channels.values():
                    if ch.kind == "info" and ch.times:
                        ch.count += sum(map(len, ch.times))
                        ch.times = []


def _survey(path: Path, want: str | None, batch_bytes: int = 0):
    """The second walk's arguments (topic, mag topic, apply the /imuscope times, the IMU-topics note,
    the magnetometer's and the IMU's rows, whether the magnetometer's stamps are set) when the file
    can be streamed; None when it needs the whole-file read (which also raises its errors)."""
    walker = _Survey(path, want, batch_bytes)
    walker.survey()
    imu_channels = [c for c in walker.channels.values() if c.kind == "imu"]
    if not imu_channels:
        return None
    topics = [c.topic for c in imu_channels]
    note = None
    if want is not None:
        chosen = [c for c in imu_channels if c.topic == want]
        if not chosen:
            return None
        imu = chosen[0]
    else:
        imu = next((c for c in imu_channels if c.topic == "/imu"), imu_channels[0])
        if len(imu_channels) > 1:
            note = f"IMU topics {', '.join(topics)}: playing {imu.topic} (pick one with FILE.mcap#/TOPIC)"
    fact = walker.facts.get(imu.id)
    if fact is None or fact["count"] < 2 or not (fact["log_ordered"] and fact["stamp_ordered"] and fact["stamped"]):
        return None
    mags = [c for c in walker.channels.values() if c.kind == "mag" and c.count]
    mag = _closest_topic(imu.topic, mags)
    if mag is not None:
        m = walker.facts[mag.id]
        if not (m["stamp_ordered"] if m["stamped"] else m["log_ordered"]):
            return None
    info = next((c for c in walker.channels.values() if c.kind == "info"), None)
    ours = info is not None and imu.topic == "/imu"
    apply_info = ours and info.count == fact["count"]
    return (imu.topic, None if mag is None else mag.topic, apply_info, note, None if mag is None else mag.count,
            fact["count"], mag is not None and walker.facts[mag.id]["stamped"], ours)


class _Stream(_Walker):
    """The second walk: each chunk's rows out once final (see the module docstring)."""

    def __init__(self, path: Path, topic: str, mag_topic: str | None, apply_info: bool, note: str | None,
                 mag_total: int | None, imu_total: int, mag_stamped: bool, ours: bool) -> None:
        super().__init__(path, want=topic, max_rows=None)
        self.capacity = STREAM_ROWS
        self.batch_bytes = 0  # chunk by chunk (imu_stream's batch_bytes: chunks decoded together, up to
        # that many bytes: faster, with that much more held at once)
        self.topic, self.mag_topic, self.apply_info = topic, mag_topic, apply_info
        self.note, self.mag_total, self.imu_total, self.mag_stamped = note, mag_total, imu_total, mag_stamped
        self.ours = ours  # written by imuscope (its orientation is a filter's output)
        self.adjusted = 0  # pending rows whose /imuscope time is already applied
        self.mag_seen = 0
        self.prev_max = -np.inf
        self.unknown = {"angular velocity": 0, "linear acceleration": 0}
        self.back = self.bad = 0
        self.first_back: tuple[float, float] | None = None
        self.first_bad: float | None = None
        self.rows_out = 0

    def _channel(self, kind: str, topic: str | None):
        return next((c for c in self.channels.values() if c.kind == kind and (topic is None or c.topic == topic)), None)

    def blocks(self) -> Iterator[np.ndarray]:
        with self._open() as f:
            for _ in self._walk_steps(f, stop_when=lambda: False):
                block = self._drain(final=False)
                if block is not None and len(block):
                    yield block
        block = self._drain(final=True)
        if block is not None and len(block):
            yield block

    def _drain(self, final: bool) -> np.ndarray | None:
        imu = self._channel("imu", self.topic)
        if imu is None or not imu.count:
            return None
        k = imu.count
        table = imu.table
        if self.apply_info:
            info = self._channel("info", None)
            times = np.concatenate(info.times) if info is not None and info.times else np.empty(0)
            take = min(k - self.adjusted, len(times))
            lo, hi = self.adjusted, self.adjusted + take
            close = np.abs(times[:take] - table[lo:hi, 0]) <= 1e-6
            table[lo:hi, 0][close] = times[:take][close]
            if info is not None:
                info.times = [times[take:]] if take < len(times) else []
            self.adjusted = hi
            k = hi  # rows without their time yet wait
        if not k:
            return None
        t = table[:k, 0]
        e = k
        mag = self._channel("mag", self.mag_topic) if self.mag_topic is not None else None
        if mag is not None:
            n_m = mag.count
            m = mag.table[:n_m] if n_m else np.empty((0, 4))
            mt = m[:, 0] if self.mag_stamped else (mag.log_ns[:n_m] / 1e9 if n_m else np.empty(0))
            at = np.searchsorted(t, mt - 5e-10, side="left")  # each reading to the first row at/after it
            if not (final or self.mag_seen + n_m >= self.mag_total):
                e = int(at[-1]) if n_m else 0  # a reading still to come may go to row at[-1] or later
            used = at < e
            if used.any():
                table[at[used], 7:10] = _microtesla(m[used, 1:4])
            consumed = n_m if final else int(used.sum())  # (in time order: the used ones come first)
            if consumed:
                rest = n_m - consumed
                mag.table[:rest] = mag.table[consumed:n_m]
                if mag.log_ns is not None:
                    mag.log_ns[:rest] = mag.log_ns[consumed:n_m]
                mag.count = rest
                self.mag_seen += consumed
        if not e:
            return None
        out = table[:e]
        for what, col in (("angular velocity", 4), ("linear acceleration", 1)):
            self.unknown[what] += int(np.isnan(out[:, col]).sum())
        half = np.isnan(out[:, 1]) != np.isnan(out[:, 4])
        out[half, 1:7] = np.nan
        ts = out[:, 0]
        prev = np.maximum.accumulate(np.concatenate(([self.prev_max], ts[:-1])))
        back = ts < prev
        if back.any():
            i = int(np.flatnonzero(back)[0])
            self.first_back = self.first_back or (float(ts[i]), float(prev[i]))
            self.back += int(back.sum())
        self.prev_max = max(self.prev_max, float(ts.max()))
        bad = ~back & refused_rows(ts, out[:, 1:4], out[:, 4:7], out[:, 7:10], out[:, 10:14])
        if bad.any():
            if self.first_bad is None:
                self.first_bad = float(ts[int(np.flatnonzero(bad)[0])])
            self.bad += int(bad.sum())
        block = out[~(back | bad)].copy()
        rest = imu.count - e  # the pending rows to the front (their room is reused)
        table[:rest] = table[e:imu.count]
        imu.log_ns[:rest] = imu.log_ns[e:imu.count]
        imu.count = rest
        self.adjusted -= e
        self.rows_out += len(block)
        return block

    def notes(self) -> list[str]:
        out = [self.note] if self.note else []
        n = self.imu_total
        for what in ("angular velocity", "linear acceleration"):
            if self.unknown[what]:
                out.append(f"{self.topic}: {what} marked unknown (covariance[0] = -1) in {self.unknown[what]:,} of "
                           f"{n:,} messages: left empty, not played as zeros")
        if self.back:
            t, after = self.first_back
            out.append(f"{self.topic}: header stamps go back ({self.back:,} rows skipped, the first at "
                       f"t={t:.6f} s after {after:.6f} s)")
        if self.bad:
            out.append(f"{self.topic}: {self.bad:,} messages refused (values not finite, beyond the "
                       f"sensors' limits, or neither raw values nor an orientation; the first at t={self.first_bad:.6f} s)")
        if self.stopped is not None:
            out.append(f"recovered {self.messages:,} messages from a damaged file: {self.stopped}")
        return out
