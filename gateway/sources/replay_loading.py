"""A recording read for replay in a background thread, so the replay starts from its first rows
while the rest loads (an hour at 400 Hz takes seconds; its first block, milliseconds).

A CSV v1 is parsed a block of lines at a time (`csv_recording.read_narrow_blocks`) straight into
column arrays sized from the file (t, accel, gyro, mag; the quaternion only once a row carries a
fused one): no list of rows, no copy of the whole file. Each published part is a prefix of the
whole. Rows the recording cannot hold (malformed, time not finite or going back, values no
sensor gives: `gateway.sample`) are skipped and counted (`on_reject(reason, count)`).
An MCAP: its first PREFIX_ROWS rows (`mcap_reader.read_imu`, to play at once), then the whole
topic a chunk at a time (`mcap_blocks`) into the same column arrays as a CSV's, or read whole when
the file needs it (chunks out of order, stamps going back); the whole replaces the first rows (they
may differ at their end: the replay then finds its place by time, never by index).

`snapshot()` is what is loaded so far (a ReplayArrays, views of the arrays being filled, or None),
`generation` counts replacements (a new generation is not a prefix of the last), `done` and
`error` tell the end. A failure after some rows keeps those rows (`error` says where it stopped).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..outputs.csv_recording import BLOCK_BYTES, RecordingError, read_narrow_blocks
from ..outputs.mcap_blocks import imu_stream
from ..outputs.mcap_reader import BATCH_BYTES, read_imu, refused_rows
from ..sample import ImuSample, sample_problem
from .replay_arrays import ReplayArrays, mcap_replay_arrays

PREFIX_ROWS = 40_000  # an MCAP's first rows, played while the whole file is read (100 s at 400 Hz)
PREFIX_FILE_BYTES = 8 << 20  # ...of an MCAP larger than this (a smaller one is read whole at once)
PUBLISH_EVERY_BLOCKS = 4  # a CSV's loaded rows are published this often (and after the first block)


class ReplayLoad:
    """One recording's load for replay (see the module docstring)."""

    def __init__(self, path: Path, topic: str | None = None, on_reject: Callable[[str, int], None] | None = None,
                 on_note: Callable[[str], None] | None = None, mcap: bool = False) -> None:
        self.path = path
        self.topic = topic
        self.mcap = mcap
        self.on_reject = on_reject or (lambda reason, count: None)
        self.on_note = on_note or (lambda note: None)
        self.generation = 0
        self.done = False
        self.error: RecordingError | None = None
        self.fraction = 0.0  # of the file read (a CSV's bytes; an MCAP: 0 until whole)
        self._snapshot: ReplayArrays | None = None
        self._finished = threading.Event()
        self._cancelled = threading.Event()
        self._thread: threading.Thread | None = None
        self._listeners: list[Callable[[], None]] = []

    # -- the caller's side --------------------------------------------------------------------
    def start(self, on_progress: Callable[[], None] | None = None) -> None:
        """Starts the thread (once); `on_progress` is called from it after each published step."""
        if on_progress is not None:
            self._listeners.append(on_progress)
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name=f"replay-load {self.path.name}", daemon=True)
            self._thread.start()

    def snapshot(self) -> ReplayArrays | None:
        return self._snapshot

    def cancel(self) -> None:
        """Stops the load at its next block (the replay was closed: nothing more is read)."""
        self._cancelled.set()

    def _check_cancelled(self) -> None:
        if self._cancelled.is_set():
            raise RecordingError(f"{self.path}: loading stopped (the replay was closed)")

    def wait(self, timeout_s: float | None = None) -> bool:
        """Waits for the end of the load; False after timeout_s."""
        return self._finished.wait(timeout_s)

    # -- the thread ---------------------------------------------------------------------------
    def _publish(self, arrays: ReplayArrays, new_generation: bool = False) -> None:
        if new_generation:
            self.generation += 1
        self._snapshot = arrays
        for listener in list(self._listeners):
            listener()

    def _run(self) -> None:
        try:
            if self.mcap:
                self._load_mcap()
            else:
                self._load_csv()
        except RecordingError as exc:
            self.error = exc
        except MemoryError:
            self.error = RecordingError(f"{self.path}: not enough memory to load it")
        finally:
            self.done = True
            self.fraction = 1.0
            self._finished.set()
            for listener in list(self._listeners):
                listener()

    def _load_mcap(self) -> None:
        try:
            large = self.path.stat().st_size > PREFIX_FILE_BYTES
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot open: {exc.strerror}") from None
        prefix = 0
        if large:
            first = mcap_replay_arrays(read_imu(self.path, self.topic, max_rows=PREFIX_ROWS))
            prefix = len(first)
            self._publish(first)
            self._check_cancelled()
        # (chunks decoded a batch at a time: a replay holds the whole recording anyway)
        stream = imu_stream(self.path, self.topic, batch_bytes=BATCH_BYTES) if large else None
        if stream is None:  # (a small file, or one that needs the whole read: chunks out of order...)
            imu = read_imu(self.path, self.topic)
            for note in imu.notes:
                self.on_note(note)
            self._publish(mcap_replay_arrays(imu), new_generation=True)
            return
        # a chunk at a time into column arrays (no table of every field): played once past the first rows
        columns = _Columns(stream.imu_total)
        published = False
        for blocks, block in enumerate(stream.blocks(), start=1):
            self._check_cancelled()
            raw = ~np.isnan(block[:, 1]) & ~np.isnan(block[:, 4])
            if stream.ours:  # (ours: the orientation beside raw values is the filter's, run again)
                block[raw, 10:14] = np.nan
            columns.append(block)  # a row with an orientation plays it (its raw values go along)
            self.fraction = min(columns.n / max(stream.imu_total, 1), 0.999)
            if (columns.n > prefix and not published) or (published and blocks % PUBLISH_EVERY_BLOCKS == 0):
                self._publish(columns.arrays(), new_generation=not published)
                published = True
        for note in stream.notes():
            self.on_note(note)
        self._publish(columns.arrays(), new_generation=not published)

    def _load_csv(self) -> None:
        try:
            size = self.path.stat().st_size
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot open: {exc.strerror}") from None
        columns: _Columns | None = None
        blocks = 0
        for block in read_narrow_blocks(self.path, on_bad_row=lambda exc: self.on_reject(str(exc), 1)):
            self._check_cancelled()
            block = self._usable(block)
            if columns is None:
                columns = _Columns(_estimated_rows(size, len(block)))
            columns.append(block)
            blocks += 1
            self.fraction = min(blocks * BLOCK_BYTES / max(size, 1), 0.999)
            if (blocks == 1 and size > BLOCK_BYTES) or blocks % PUBLISH_EVERY_BLOCKS == 0:
                self._publish(columns.arrays())
        self._publish(columns.arrays() if columns is not None else _Columns(0).arrays())

    def _usable(self, block: np.ndarray) -> np.ndarray:
        """The block's rows a replay can play; the others told (with the reason of the first)."""
        t, a, g, m = block[:, 0], block[:, 1:4], block[:, 4:7], block[:, 7:10]
        raw = ~np.isnan(a[:, 0])
        q = block[:, 10:14] if block.shape[1] == 14 else np.full((len(block), 4), np.nan)
        fused_q = np.where(raw[:, None], np.nan, q)  # a recorded orientation beside raw values is not played
        if block.shape[1] == 14:
            if not block.flags.writeable:
                block = block.copy()
            block[:, 10:14] = fused_q  # (the filter's output of a row recorded with its raw values)
        bad = refused_rows(t, a, g, m, fused_q)
        if not bad.any():
            return block
        rows = np.flatnonzero(bad)
        i = int(rows[0])
        sample = _sample(block, i)
        self.on_reject(f"t={sample.t_s:g} s: {sample_problem(sample) or 'no usable value'}", len(rows))
        return block[~bad]


def _estimated_rows(size: int, first_rows: int) -> int:
    """Rows of a file of `size` bytes from its first block's (a few percent more: room to grow)."""
    per_row = BLOCK_BYTES / max(first_rows, 1)
    return int(size / per_row * 1.03) + 1024


def _sample(block: np.ndarray, i: int) -> ImuSample:
    row = block[i].tolist()
    vec = lambda lo: None if math.isnan(row[lo]) else tuple(row[lo:lo + 3])  # noqa: E731
    accel = vec(1)
    q = tuple(row[10:14]) if len(row) == 14 and accel is None else None
    return ImuSample(t_s=row[0], accel_mps2=accel, gyro_radps=vec(4), mag_uT=vec(7), quat=q)


class _Columns:
    """Column arrays filled a block at a time; grown by half (a new set, the old ones left to the
    snapshots that still view them) when the estimate falls short."""

    def __init__(self, capacity: int) -> None:
        self.n = 0
        self._alloc(max(capacity, 1))

    def _alloc(self, capacity: int) -> None:
        old = getattr(self, "t", None)
        t, a, g, m = np.empty(capacity), np.empty((capacity, 3)), np.empty((capacity, 3)), np.empty((capacity, 3))
        q = None if getattr(self, "q", None) is None else np.empty((capacity, 4))
        if old is not None:
            n = self.n
            t[:n], a[:n], g[:n], m[:n] = self.t[:n], self.a[:n], self.g[:n], self.m[:n]
            if q is not None:
                q[:n] = self.q[:n]
        self.t, self.a, self.g, self.m, self.q = t, a, g, m, q

    def append(self, block: np.ndarray) -> None:
        n, k = self.n, len(block)
        if n + k > len(self.t):
            self._alloc(max(n + k, len(self.t) * 3 // 2))
        # (the loaders leave a quaternion only on the rows that play it: a fused row)
        if block.shape[1] == 14 and self.q is None and (~np.isnan(block[:, 10])).any():
            self.q = np.empty((len(self.t), 4))  # the first fused row: rows before it have none
            self.q[:n] = np.nan
        self.t[n:n + k], self.a[n:n + k] = block[:, 0], block[:, 1:4]
        self.g[n:n + k], self.m[n:n + k] = block[:, 4:7], block[:, 7:10]
        if self.q is not None:
            self.q[n:n + k] = block[:, 10:14] if block.shape[1] == 14 else np.nan
        self.n = n + k

    def arrays(self) -> ReplayArrays:
        n = self.n
        return ReplayArrays(self.t[:n], self.a[:n], self.g[:n], self.m[:n], None if self.q is None else self.q[:n])
