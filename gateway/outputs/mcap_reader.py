"""Reading an MCAP's IMU: ours (`/imu`, `/mag`, `/imuscope`) and anyone's `sensor_msgs/msg/Imu`
(optionally with `sensor_msgs/msg/MagneticField`), into arrays.

The file is walked record by record (no summary needed, so a file cut off mid-chunk reads up to its
last complete chunk and says where it stopped). Every chunk is checked before it is decompressed:
one declaring more than MAX_CHUNK_MIB uncompressed is refused with one line naming it, and the
decompression itself is bounded by what the chunk declares. Every failure of the file, of zstd, lz4
or the ROS 2 decoder is one line (McapReadError, a RecordingError).

Messages of a fixed layout (our `/imu` and `/mag`, any standard Imu or MagneticField; our `/imuscope`
sample times) are decoded with numpy a batch of indexed chunks at a time (`mcap_fixed.py`, BATCH_BYTES
of chunks in one reused buffer); any other message goes through mcap-ros2-support's decoder, one at a
time (FIXED_LAYOUT = False sends every one there: the tests' oracle).

Rows come out in log-time order, whatever the order of the chunks. A row's time is its header stamp
(our own files: the exact sensor time from `/imuscope`), or the log time when no stamp is set. A
stamp going back skips the rows until time passes the last one again (counted in one note). A field
marked unknown (covariance element 0 = -1) is NaN, never zero; a row whose values are not finite or
beyond the sensors' limits (`gateway.sample`) is refused and counted: the same rule for replay,
`filter` and `export`.
"""

from __future__ import annotations

import contextlib
import io
import os
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .csv_recording import RecordingError
from .mcap_fixed import MESSAGE_HEAD, cdr_layout, info_times, records_at
from ..sample import ACCEL_LIMIT_MPS2, GYRO_LIMIT_RADPS, MAG_LIMIT_UT, QUAT_NORM_MAX, QUAT_NORM_MIN
from ..quaternion_np import from_xyzw

MAGIC = b"\x89MCAP0\r\n"
MAX_CHUNK_MIB = 64  # a chunk declaring more than this uncompressed is refused (ours are 1 MiB)
MAX_RECORD_BYTES = MAX_CHUNK_MIB << 20  # any other record read into memory (attachments are skipped)
BLOCK_ROWS = 65536  # rows checked at a time once read (bounds the temporaries of an hour's rows)
BATCH_BYTES = 8 << 20  # indexed chunks decoded together up to this many bytes (numpy's calls amortized)
IMU_TYPES = ("sensor_msgs/msg/Imu", "sensor_msgs/Imu")
MAG_TYPES = ("sensor_msgs/msg/MagneticField", "sensor_msgs/MagneticField")
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_MESSAGE_INDEX, OP_ATTACHMENT, OP_DATA_END = 7, 9, 15
UT_PER_T = 1e6
_MSG_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log time, publish time
_REC_HEAD = struct.Struct("<BQ")
FIXED_LAYOUT = True  # standard Imu/MagneticField messages decoded a chunk at a time (mcap_fixed.py); False:
# every message through mcap-ros2-support's decoder (the tests' oracle)


class McapReadError(RecordingError):
    """An MCAP that cannot be read as an IMU recording; the message is one line naming the file."""


@dataclass
class ImuArrays:
    """One IMU topic of an MCAP as arrays (N rows, log-time order); NaN marks an absent value."""

    path: Path
    topic: str
    mag_topic: str | None
    t_s: np.ndarray
    accel_mps2: np.ndarray
    gyro_radps: np.ndarray
    mag_uT: np.ndarray
    quat: np.ndarray  # N x 4 (w, x, y, z); NaN rows: orientation not provided
    ours: bool  # written by imuscope (its orientation is a filter's output, re-run on replay)
    imu_topics: list[str]
    notes: list[str] = field(default_factory=list)  # one line each: what was skipped, where it stopped
    stopped: str | None = None  # why reading ended before the footer (None: the whole file was read)
    refused: int = 0  # rows refused (non-finite, beyond the sensors' limits, stamps going back)
    messages: int = 0  # messages read, on every channel
    log_start_s: float | None = None  # the first row's log time (s; Unix time when written live)

    def __len__(self) -> int:
        return len(self.t_s)

    @property
    def has_raw(self) -> np.ndarray:
        return np.isfinite(self.accel_mps2[:, 0]) & np.isfinite(self.gyro_radps[:, 0])

    def summary(self) -> str:
        """The notes as one line ('' when there is nothing to say)."""
        return "; ".join(self.notes)


def split_topic(spec: str) -> tuple[str, str | None]:
    """`FILE.mcap#/topic` -> (FILE.mcap, /topic); no `#/`: (spec, None)."""
    head, sep, topic = spec.rpartition("#/")
    if sep and head.lower().endswith(".mcap"):
        return head, "/" + topic
    return spec, None


def imu_topics(path: str | os.PathLike) -> list[str]:
    """The topics of sensor_msgs/msg/Imu channels (for a list to pick from), from the summary when
    the file has one, else by reading it; [] if unreadable."""
    listed = _summary_imu_topics(Path(path))
    if listed is not None:
        return listed
    try:
        return _Walker(Path(path), want=None, max_rows=0).topics_only()
    except RecordingError:
        return []


def read_imu(path: str | os.PathLike, topic: str | None = None, *, max_rows: int | None = None) -> ImuArrays:
    """The IMU topic `topic` (None: the only one, else `/imu`, else the first) of an MCAP as arrays.
    `max_rows`: stop after about this many rows (a quick look at the start: the IMU topics then come
    from the file's summary, where it has one, as the rest of the file may define more). Raises
    McapReadError."""
    listed = _summary_imu_topics(Path(path)) if max_rows is not None else None
    picked = topic is None and listed is not None and len(listed) > 1
    if picked:
        topic = "/imu" if "/imu" in listed else listed[0]
    imu = _Walker(Path(path), want=topic, max_rows=max_rows).read()
    if listed:
        imu.imu_topics = listed
    if picked:
        imu.notes.insert(0, f"IMU topics {', '.join(listed)}: playing {imu.topic} (pick one with FILE.mcap#/TOPIC)")
    return imu


def _summary_imu_topics(path: Path) -> list[str] | None:
    """The sensor_msgs/msg/Imu topics the file's summary lists; None without a (readable) summary,
    or with one larger than MAX_RECORD_BYTES (its footer read first: a hostile one costs nothing)."""
    try:
        from mcap.reader import make_reader
        with open(path, "rb") as f:
            size = f.seek(0, os.SEEK_END)
            if size < 8 + 29 + 8:
                return None
            f.seek(size - 8 - 29)
            footer = f.read(29 + 8)
            op, length, summary_start = struct.unpack_from("<BQQ", footer, 0)
            if (op != OP_FOOTER or length != 20 or footer[29:] != MAGIC or not 8 <= summary_start < size
                    or size - summary_start > MAX_RECORD_BYTES):
                return None
            f.seek(0)
            summary = make_reader(f).get_summary()
    except Exception:  # noqa: BLE001 - no summary (cut off) or a damaged one
        return None
    if summary is None:
        return None
    return [c.topic for _, c in sorted(summary.channels.items())
            if getattr(summary.schemas.get(c.schema_id), "name", None) in IMU_TYPES]


# -- the file's records -------------------------------------------------------------------------

class _Channel:
    __slots__ = ("id", "topic", "schema_name", "encoding", "msgdef", "schema_encoding", "kind",
                 "starts", "ends", "log", "table", "log_ns", "count", "times", "standard", "generic", "stamped")

    def __init__(self, cid: int, topic: str, encoding: str, schema: tuple[str, str, bytes] | None) -> None:
        self.id, self.topic, self.encoding = cid, topic, encoding
        self.schema_name, self.schema_encoding, self.msgdef = schema if schema else ("", "", b"")
        self.kind = ("imu" if self.schema_name in IMU_TYPES else "mag" if self.schema_name in MAG_TYPES
                     else "info" if topic == "/imuscope" and encoding == "json" else None)
        self.starts: list[int] = []  # the messages of the chunk being read: data offsets, log times
        self.ends: list[int] = []
        self.log: list[int] = []
        self.table: np.ndarray | None = None  # decoded rows so far (capacity grows; untouched pages cost nothing)
        self.log_ns: np.ndarray | None = None
        self.count = 0
        self.times: list[np.ndarray] = []  # /imuscope: exact sensor times, per chunk
        self.standard: bool | None = None
        self.generic = None
        self.stamped = False  # a header stamp set (MagneticField: its log times no longer kept)


class _Walker:
    def __init__(self, path: Path, want: str | None, max_rows: int | None) -> None:
        self.path = path
        self.want = want
        self.max_rows = max_rows
        self.schemas: dict[int, tuple[str, str, bytes]] = {}
        self.channels: dict[int, _Channel] = {}
        self.stopped: str | None = None
        self.library = ""
        self.messages = 0
        # indexed chunks not decoded yet: their data one after the other in one buffer (reused), and
        # their messages (_indexed); a quick look (max_rows) goes chunk by chunk
        self.batch_bytes = BATCH_BYTES if max_rows is None else 0
        self._buffer: bytearray | None = None
        self._used = 0
        self._batch: list = []
        self._batch_buf = None  # (the batch's chunks: buf[at:at + size] each)
        self._taken = False  # a batch taken since the walk's last step
        try:  # rows' room: one per 16 bytes of file at most (only the pages written are ever touched)
            self.capacity = max(4096, path.stat().st_size // 16) if max_rows is None else max_rows + 4096
        except OSError:
            self.capacity = 4096

    def _fail(self, what: str) -> McapReadError:
        return McapReadError(f"{self.path}: {what}")

    # walking
    def _open(self):
        try:
            f = open(self.path, "rb")
        except OSError as exc:
            raise self._fail(f"cannot open: {exc.strerror or exc}") from None
        if f.read(8) != MAGIC:
            f.close()
            raise self._fail("not an MCAP file (no MCAP magic at the start)")
        return f

    def topics_only(self) -> list[str]:
        with self._open() as f:
            self._walk(f, stop_when=lambda: any(c.kind == "imu" for c in self.channels.values()) and False,
                       collect=False)
        return [c.topic for c in self.channels.values() if c.kind == "imu"]

    def _walk(self, f, stop_when: Callable[[], bool], collect: bool = True) -> None:
        for _ in self._walk_steps(f, stop_when, collect):
            pass

    def _walk_steps(self, f, stop_when: Callable[[], bool], collect: bool = True):
        """The walk through the file's records, yielding after each chunk's rows are taken (a batch of
        indexed chunks' rows: `_indexed`), and before `stop_when` is asked."""
        for _ in self._record_steps(f, stop_when, collect):
            if self._taken or not self._batch:  # (rows taken since the last step, or none held back)
                self._taken = False
                yield
        self._take_batch()

    def _record_steps(self, f, stop_when: Callable[[], bool], collect: bool):
        offset = 8
        pending: list = []  # a chunk (body, offset) and the message index records after it

        def flush() -> None:
            if pending:
                (body, at), indexes = pending[0], pending[1:]
                pending.clear()
                self._chunk(body, at, collect, indexes)

        while True:
            if not pending:
                yield
                if stop_when():
                    return
            head = f.read(9)
            if not head:
                flush()
                self.stopped = "the file is cut off: it ends without a footer (read up to its last complete chunk)"
                return
            if len(head) < 9:
                flush()
                self.stopped = f"the file is cut off mid-record at byte {offset} (read up to there)"
                return
            op, length = _REC_HEAD.unpack(head)
            if op == OP_MESSAGE_INDEX and pending and length <= MAX_RECORD_BYTES:
                body = f.read(length)
                if len(body) == length:
                    pending.append(body)
                    offset += 9 + length
                    continue
            flush()
            if op == OP_FOOTER:
                return
            yield
            if stop_when():  # (a chunk right after a chunk: the check at the top never ran)
                return
            if op == OP_ATTACHMENT or (op not in (OP_HEADER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK)):
                # attachments, indexes, statistics...: skipped without reading them into memory
                here = f.tell()
                f.seek(0, os.SEEK_END)
                size = f.tell()
                if here + length > size:
                    self.stopped = f"the file is cut off mid-record at byte {offset} (read up to there)"
                    return
                f.seek(here + length)
                offset = here + length
                if op == OP_DATA_END and not collect:
                    return
                continue
            if op == OP_CHUNK and length > MAX_RECORD_BYTES + 4096:
                raise self._fail(f"chunk at byte {offset} is {length / 2**20:.0f} MiB compressed "
                                 f"(limit {MAX_CHUNK_MIB} MiB): refused")
            if length > MAX_RECORD_BYTES:
                raise self._fail(f"record at byte {offset} declares {length / 2**20:.0f} MiB "
                                 f"(limit {MAX_CHUNK_MIB} MiB): refused")
            body = f.read(length)
            if len(body) < length:
                self.stopped = (f"the file is cut off mid-{'chunk' if op == OP_CHUNK else 'record'} at byte "
                                f"{offset} (read up to the last complete chunk)")
                return
            if op == OP_CHUNK:
                pending.append((body, offset))
            elif op == OP_HEADER:
                self._header(body, offset)
            else:
                self._records(body, 0, len(body), op, offset, collect, single=True)
            offset += 9 + length

    def _header(self, body: bytes, offset: int) -> None:
        try:
            n = struct.unpack_from("<I", body, 0)[0]
            pos = 4 + n
            n2 = struct.unpack_from("<I", body, pos)[0]
            self.library = body[pos + 4:pos + 4 + n2].decode("utf-8", "replace")
        except struct.error:
            raise self._fail(f"malformed header record at byte {offset}") from None

    def _chunk(self, body: bytes, offset: int, collect: bool, indexes: list[bytes] = ()) -> None:
        try:
            start, end, size, crc, clen = struct.unpack_from("<QQQII", body, 0)
            compression = body[32:32 + clen].decode("ascii")
            (rlen,) = struct.unpack_from("<Q", body, 32 + clen)
        except (struct.error, UnicodeDecodeError):
            raise self._fail(f"malformed chunk at byte {offset}") from None
        data = memoryview(body)[40 + clen:40 + clen + rlen]
        if len(data) != rlen:
            raise self._fail(f"malformed chunk at byte {offset}: its records run past its end")
        if size > MAX_CHUNK_MIB << 20:
            raise self._fail(f"chunk at byte {offset} declares {size / 2**20:.0f} MiB uncompressed "
                             f"(limit {MAX_CHUNK_MIB} MiB): refused")
        batched = bool(collect and indexes and size + 1 <= self.batch_bytes)
        if batched:  # decompressed after the batch's chunks (the batch decoded first if it is full)
            if self._used + size + 1 > self.batch_bytes:
                self._take_batch()
            if self._buffer is None:
                self._buffer = bytearray(self.batch_bytes)
            at = self._used
            raw = self._decompress(compression, data, size, offset, memoryview(self._buffer)[at:at + size + 1])
            buf = memoryview(self._buffer)[:at + size]
        else:
            at = 0
            buf = raw = self._decompress(compression, data, size, offset)
        if crc and zlib.crc32(raw) != crc:
            raise self._fail(f"chunk at byte {offset}: CRC mismatch (the file is damaged)")
        if collect and indexes and self._indexed(buf, at, size, offset, indexes):
            self._batch_buf = buf
            if batched:
                self._used = at + size
            else:
                self._take_batch()
            return
        self._take_batch()  # (the rows in file order)
        self._records(raw, 0, len(raw), None, offset, collect, single=False)

    def _indexed(self, buf, at: int, size: int, offset: int, indexes: list[bytes]) -> bool:
        """The chunk's messages (its data: buf[at:at + size]) found through the message index records
        after it (no walk through its records), when every channel is known: added to the batch
        (where every offset is checked to point at its message, `_located`). False (nothing taken)
        otherwise, and the chunk is walked."""
        parts = []
        total = 0
        for body in indexes:
            if len(body) < 6:
                return False
            cid, nbytes = struct.unpack_from("<HI", body, 0)
            if nbytes % 16 or 6 + nbytes > len(body):
                return False
            ch = self.channels.get(cid)
            if ch is None:
                return False
            total += nbytes // 16
            if not (ch.kind is not None and self._keep(ch)) or not nbytes:
                continue
            parts.append((ch, np.frombuffer(body, dtype="<u8", count=nbytes // 8, offset=6)[1::2]))
        self._batch.append((at, size, offset, total, parts))
        return True

    def _take_batch(self) -> None:
        """The batch's messages decoded, each channel's at once (its chunks' data: one buffer, the
        last chunk's `buf`). A chunk whose index does not point at its messages is walked instead."""
        batch, self._batch, self._used = self._batch, [], 0
        if not batch:
            return
        self._taken = True
        buf = self._batch_buf
        found = self._located(buf, batch)
        if found is None:  # an index lies: each chunk on its own, in order, a liar walked
            for item in batch:
                found = self._located(buf, [item])
                if found is None:
                    at, size, offset = item[:3]
                    self._records(buf[at:at + size], 0, size, None, offset, True, single=False)
                    continue
                self.messages += item[3]
                for ch, starts, ends, log in found:
                    self._take(ch, buf, starts, ends, log)
            return
        self.messages += sum(item[3] for item in batch)
        for ch, starts, ends, log in found:
            self._take(ch, buf, starts, ends, log)

    def _located(self, buf, batch: list) -> list | None:
        """Per channel of the chunks in `batch`, its messages' data offsets in `buf` (file order),
        ends and log times, when every index entry points at a message of its channel inside its
        chunk and no two messages overlap; None otherwise."""
        per_channel: dict[int, tuple] = {}
        for at, size, _offset, _total, parts in batch:
            for ch, offsets in parts:
                entry = per_channel.setdefault(ch.id, (ch, [], []))
                entry[1].append(offsets.astype(np.int64) + at)
                entry[2].append(np.full(len(offsets), at + size, dtype=np.int64))
        found, spans = [], []
        for ch, offsets, limits in per_channel.values():
            off, hi = (np.concatenate(offsets), np.concatenate(limits)) if len(offsets) > 1 else (offsets[0], limits[0])
            if (off > hi - 31).any():
                return None
            if (off[1:] < off[:-1]).any():  # file order (an index need not be)
                order = np.argsort(off, kind="stable")
                off, hi = off[order], hi[order]
            head = records_at(buf, off, MESSAGE_HEAD)
            if (head["op"] != OP_MESSAGE).any() or (head["channel"] != ch.id).any():
                return None
            length = head["length"]
            if (length < 22).any() or (length > MAX_RECORD_BYTES).any():
                return None
            ends = off + 9 + length.astype(np.int64)
            if (ends > hi).any():
                return None
            found.append((ch, off + 31, ends, head["log_time"]))
            spans.append(np.stack([off, ends]))
        if len(spans) > 1 or (spans and len(spans[0][0]) > 1):
            # no two entries on one message (nor messages overlapping): never more read than the chunks
            spans = np.concatenate(spans, axis=1)
            spans = spans[:, np.argsort(spans[0], kind="stable")]
            if (spans[0, 1:] < spans[1, :-1]).any():
                return None
        return found

    def _decompress(self, compression: str, data, size: int, offset: int, into: memoryview | None = None):
        """The chunk's `size` bytes, decompressed (never more than size + 1 of them); `into`: into
        this room (size + 1 bytes), a view of the bytes is returned."""
        try:
            if compression == "zstd":
                import zstandard
                reader = zstandard.ZstdDecompressor().stream_reader(data)
                if into is None:
                    raw = reader.read(size + 1)
                else:
                    n = got = 0
                    while n < len(into) and (got := reader.readinto(into[n:])):
                        n += got
                    raw = into[:n]
            elif compression in ("", "lz4"):
                if compression == "":
                    raw = data
                else:
                    import lz4.frame
                    raw = lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=size + 1)
                if into is not None and len(raw) <= len(into):
                    into[:len(raw)] = raw
                    raw = into[:len(raw)]
            else:
                raise self._fail(f"chunk at byte {offset}: unknown compression {compression[:20]!r}")
        except McapReadError:
            raise
        except Exception as exc:  # noqa: BLE001 - zstd, lz4: one line whatever they raise
            raise self._fail(f"chunk at byte {offset} does not decompress ({compression}: "
                             f"{_one_line(exc)})") from None
        if len(raw) != size:
            raise self._fail(f"chunk at byte {offset} holds {'more' if len(raw) > size else 'less'} than the "
                             f"{size} bytes it declares (damaged)")
        return raw

    def _records(self, buf: bytes, pos: int, end: int, op_known, offset: int, collect: bool, single: bool) -> None:
        """The records in buf[pos:end] (a chunk's), or one record's body (single)."""
        if single:
            self._one(op_known, buf, 0, end, offset, collect)
            return
        channels = self.channels
        wanted: dict[int, Any] = {}
        touched: dict[int, _Channel] = {}
        msg_head = _MSG_HEAD.unpack_from
        while pos < end:
            if pos + 9 > end:
                raise self._fail(f"chunk at byte {offset}: a record runs past the chunk's end")
            if buf[pos] == OP_MESSAGE and pos + 31 <= end:
                _, length, cid, _seq, log_time, _pub = msg_head(buf, pos)
                self.messages += 1
                stop = pos + 9 + length
                if stop > end or length < 22:
                    raise self._fail(f"chunk at byte {offset}: a message runs past the chunk's end")
                ch = wanted.get(cid)
                if ch is None:
                    ch = channels.get(cid)
                    if ch is None:
                        raise self._fail(f"chunk at byte {offset}: a message on channel {cid}, never defined")
                    ch = ch if (collect and ch.kind is not None and self._keep(ch)) else False
                    wanted[cid] = ch
                    if ch:
                        touched[cid] = ch
                if ch:
                    ch.starts.append(pos + 31)
                    ch.ends.append(stop)
                    ch.log.append(log_time)
                pos = stop
                continue
            op, length = _REC_HEAD.unpack_from(buf, pos)
            stop = pos + 9 + length
            if stop > end:
                raise self._fail(f"chunk at byte {offset}: a record runs past the chunk's end")
            self._one(op, buf, pos + 9, stop, offset, collect)
            wanted.clear()  # a channel may have been defined
            pos = stop
        for ch in touched.values():
            self._take(ch, buf)

    def _take(self, ch: _Channel, buf: bytes, starts=None, ends=None, log=None) -> None:
        """Decodes the messages of `ch` collected from `buf` (or at these offsets) into its table."""
        if starts is None:
            if not ch.starts:
                return
            starts, ends = np.array(ch.starts, dtype=np.int64), np.array(ch.ends, dtype=np.int64)
            log = np.array(ch.log, dtype=np.uint64)
            ch.starts, ch.ends, ch.log = [], [], []
        if ch.kind == "info":
            ch.times.append(info_times(buf, starts, ends))
            return
        width = 37 if ch.kind == "imu" else 12
        if ch.standard is None:
            ch.standard = _standard_shape(ch, IMU_SHAPE if width == 37 else MAG_SHAPE)
        k = len(starts)
        used = _USED_IMU if width == 37 else _USED_MAG
        values, stamp = np.empty((k, len(used))), np.empty(k)
        ok = (cdr_layout(buf, starts, ends, width, used, values, stamp) if ch.standard and FIXED_LAYOUT
              else np.zeros(k, bool))
        for i in np.flatnonzero(~ok):
            if ch.generic is None:
                ch.generic = _generic_decoder(ch, width, self._fail)
            every, stamp[i] = ch.generic(bytes(buf[starts[i]:ends[i]]))
            values[i] = [every[j] for j in used]
        if width == 37:  # (values: orientation x y z w, its covariance[0], gyro, its [0], accel, its [0])
            rows = np.empty((k, 14))
            rows[:, 0] = stamp
            rows[:, 1:4] = values[:, 9:12]
            rows[:, 1:4][values[:, 12] == -1] = np.nan
            rows[:, 4:7] = values[:, 5:8]
            rows[:, 4:7][values[:, 8] == -1] = np.nan
            rows[:, 7:10] = np.nan
            rows[:, 10:14] = from_xyzw(values[:, 0:4])
            rows[:, 10:14][values[:, 4] == -1] = np.nan
        else:
            rows = np.empty((k, 4))
            rows[:, 0] = stamp
            rows[:, 1:4] = values
        self._append(ch, rows, log.astype(np.int64))

    def _append(self, ch: _Channel, rows: np.ndarray, log: np.ndarray) -> None:
        """Rows to the channel's table, with their log times; a MagneticField topic's log times only
        until a header stamp is set (they stand in for stamps left at zero, nothing else)."""
        need = ch.count + len(rows)
        if ch.kind == "mag" and not ch.stamped and rows[:, 0].any():
            ch.stamped, ch.log_ns = True, None
        keep_log = not ch.stamped
        if ch.table is None or need > len(ch.table):
            capacity = max(need * 2, self.capacity)
            table = np.empty((capacity, rows.shape[1]))
            log_ns = np.empty(capacity, dtype=np.int64) if keep_log else None
            if ch.table is not None:
                table[:ch.count] = ch.table[:ch.count]
                if keep_log:
                    log_ns[:ch.count] = ch.log_ns[:ch.count]
            ch.table, ch.log_ns = table, log_ns
        ch.table[ch.count:need] = rows
        if keep_log:
            ch.log_ns[ch.count:need] = log
        ch.count = need

    def _one(self, op: int, buf: bytes, pos: int, end: int, offset: int, collect: bool) -> None:
        try:
            if op == OP_SCHEMA:
                (sid,) = struct.unpack_from("<H", buf, pos)
                name, p = _string(buf, pos + 2, end)
                encoding, p = _string(buf, p, end)
                (n,) = struct.unpack_from("<I", buf, p)
                if p + 4 + n > end:
                    raise struct.error("schema data past the record")
                self.schemas[sid] = (name, encoding, bytes(buf[p + 4:p + 4 + n]))
            elif op == OP_CHANNEL:
                cid, sid = struct.unpack_from("<HH", buf, pos)
                topic, p = _string(buf, pos + 4, end)
                encoding, p = _string(buf, p, end)
                if cid not in self.channels:
                    self.channels[cid] = _Channel(cid, topic, encoding, self.schemas.get(sid))
            elif op == OP_MESSAGE:  # a message outside any chunk (an unchunked file)
                self._take_batch()  # (the rows in file order)
                cid, _seq, log_time = struct.unpack_from("<HIQ", buf, pos)
                self.messages += 1
                ch = self.channels.get(cid)
                if ch is not None and collect and ch.kind is not None and self._keep(ch):
                    ch.starts.append(pos + 22)
                    ch.ends.append(end)
                    ch.log.append(log_time)
                    self._take(ch, buf)
        except (struct.error, UnicodeDecodeError):
            raise self._fail(f"malformed record (opcode {op}) in the record at byte {offset}") from None

    def _keep(self, ch: _Channel) -> bool:
        if ch.kind != "imu":
            return True
        return self.want is None or ch.topic == self.want

    # reading
    def read(self) -> ImuArrays:
        with self._open() as f:
            rows = self.max_rows

            def enough() -> bool:
                return rows is not None and sum(c.count for c in self.channels.values()
                                                if c.kind == "imu") >= rows
            self._walk(f, enough)
        imu_channels = [c for c in self.channels.values() if c.kind == "imu"]
        topics = [c.topic for c in imu_channels]
        if not imu_channels:
            raise self._fail("no sensor_msgs/msg/Imu topic in this MCAP"
                             + (f" (stopped early: {self.stopped})" if self.stopped else ""))
        notes: list[str] = []
        if self.want is not None:
            chosen = [c for c in imu_channels if c.topic == self.want]
            if not chosen:
                raise self._fail(f"no sensor_msgs/msg/Imu topic {self.want} (IMU topics: {', '.join(topics)})")
            imu = chosen[0]
        else:
            imu = next((c for c in imu_channels if c.topic == "/imu"), imu_channels[0])
            if len(imu_channels) > 1:
                notes.append(f"IMU topics {', '.join(topics)}: playing {imu.topic} (pick one with FILE.mcap#/TOPIC)")
        mags = [c for c in self.channels.values() if c.kind == "mag" and c.count]
        mag = _closest_topic(imu.topic, mags)
        info = next((c for c in self.channels.values() if c.kind == "info"), None)
        ours = info is not None and imu.topic == "/imu"
        if not imu.count:
            raise self._fail(f"no {imu.topic} message could be read" + (f": {self.stopped}" if self.stopped else ""))
        return self._arrays(imu, mag, info if ours else None, topics, notes, ours)

    def _arrays(self, imu: _Channel, mag: _Channel | None, info: _Channel | None, topics: list[str],
                notes: list[str], ours: bool) -> ImuArrays:
        n = imu.count
        table, log_ns = imu.table[:n], imu.log_ns[:n]
        in_order = bool((np.diff(log_ns) >= 0).all())
        order = None
        if not in_order:
            notes.append(f"{imu.topic}: messages put in log-time order (the file's order differs)")
            order = np.argsort(log_ns, kind="stable")
            table, log_ns = table[order], log_ns[order]
        t_s = table[:, 0]
        if n > 1 and not t_s.any():  # a publisher that leaves the stamps at zero: its log times
            t_s[:] = log_ns / 1e9
            notes.append(f"{imu.topic}: header stamps all zero: the log times are used")
        if info is not None and info.times and sum(map(len, info.times)) == n:
            times, info.times = info.times, []
            if order is not None:
                times = [np.concatenate(times)[order]]
            lo = 0
            for info_t in times:  # (chunk by chunk: no second copy of the times)
                hi = lo + len(info_t)
                close = np.abs(info_t - t_s[lo:hi]) <= 1e-6
                t_s[lo:hi][close] = info_t[close]  # the exact sensor time where it agrees with the stamp
                lo = hi
            del times
        for what, col in (("angular velocity", 4), ("linear acceleration", 1)):
            unknown = int(np.isnan(table[:, col]).sum())
            if unknown:
                notes.append(f"{imu.topic}: {what} marked unknown (covariance[0] = -1) in {unknown:,} of {n:,} "
                             "messages: left empty, not played as zeros")
        half = np.isnan(table[:, 1]) != np.isnan(table[:, 4])  # a filter needs both: neither is kept
        table[half, 1:7] = np.nan
        if mag is not None:
            m = mag.table[:mag.count]
            mt = m[:, 0] if mag.stamped or mag.count == 1 else mag.log_ns[:mag.count] / 1e9
            morder = None if (mt[1:] >= mt[:-1]).all() else np.argsort(mt, kind="stable")
            for lo in range(0, mag.count, BLOCK_ROWS):  # in time order, a block at a time (bounded temporaries)
                pick = slice(lo, lo + BLOCK_ROWS) if morder is None else morder[lo:lo + BLOCK_ROWS]
                at = np.searchsorted(t_s, mt[pick] - 5e-10, side="left")  # each reading to the first row at/after it
                inside = at < n
                table[at[inside], 7:10] = _microtesla(m[pick][inside, 1:4])
            del m, mt, morder
            mag.table = mag.log_ns = None  # (its memory back before the checks)
        refused = 0
        # stamps going back: the rows until time passes the last one again are skipped
        prev_max = np.maximum.accumulate(np.concatenate(([-np.inf], t_s[:-1])))
        back = t_s < prev_max
        if back.any():
            first = int(np.flatnonzero(back)[0])
            notes.append(f"{imu.topic}: header stamps go back ({int(back.sum()):,} rows skipped, the first at "
                         f"t={t_s[first]:.6f} s after {prev_max[first]:.6f} s)")
            refused += int(back.sum())
        bad = np.zeros(n, dtype=bool)
        for lo in range(0, n, BLOCK_ROWS):
            rows = table[lo:lo + BLOCK_ROWS]
            bad[lo:lo + BLOCK_ROWS] = refused_rows(rows[:, 0], rows[:, 1:4], rows[:, 4:7], rows[:, 7:10], rows[:, 10:14])
        bad &= ~back
        if bad.any():
            first = int(np.flatnonzero(bad)[0])
            notes.append(f"{imu.topic}: {int(bad.sum()):,} messages refused (values not finite, beyond the "
                         f"sensors' limits, or neither raw values nor an orientation; the first at t={t_s[first]:.6f} s)")
            refused += int(bad.sum())
        if refused:
            keep = ~(back | bad)
            table = table[keep]
        if self.stopped is not None and self.max_rows is None:
            notes.append(f"recovered {self.messages:,} messages from a damaged file: {self.stopped}")
        return ImuArrays(path=self.path, topic=imu.topic, mag_topic=mag.topic if mag else None,
                         t_s=table[:, 0], accel_mps2=table[:, 1:4], gyro_radps=table[:, 4:7],
                         mag_uT=table[:, 7:10], quat=table[:, 10:14], ours=ours, imu_topics=topics, notes=notes,
                         stopped=self.stopped, refused=refused, messages=self.messages,
                         log_start_s=float(log_ns[0]) / 1e9 if len(log_ns) else None)


def _closest_topic(imu_topic: str, mags: list[_Channel]) -> _Channel | None:
    """The MagneticField topic that goes with an IMU topic: `/mag` for ours, else the one sharing
    the longest leading path with it."""
    if not mags:
        return None

    def shared(c: _Channel) -> int:
        a, b = imu_topic.split("/"), c.topic.split("/")
        n = 0
        while n < min(len(a), len(b)) and a[n] == b[n]:
            n += 1
        return n
    return max(mags, key=lambda c: (c.topic == "/mag" and imu_topic == "/imu", shared(c), -c.id))


def _string(buf: bytes, pos: int, end: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    if pos + 4 + n > end:
        raise struct.error("string past the record")
    return bytes(buf[pos + 4:pos + 4 + n]).decode("utf-8"), pos + 4 + n


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())[:160]
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


# -- decoding -------------------------------------------------------------------------------------

IMU_SHAPE = [("std_msgs/Header", "header"), ("geometry_msgs/Quaternion", "orientation"),
             ("float64[9]", "orientation_covariance"), ("geometry_msgs/Vector3", "angular_velocity"),
             ("float64[9]", "angular_velocity_covariance"), ("geometry_msgs/Vector3", "linear_acceleration"),
             ("float64[9]", "linear_acceleration_covariance")]
MAG_SHAPE = [("std_msgs/Header", "header"), ("geometry_msgs/Vector3", "magnetic_field"),
             ("float64[9]", "magnetic_field_covariance")]
DEPENDENCY_SHAPES = {"std_msgs/Header": [("builtin_interfaces/Time", "stamp"), ("string", "frame_id")],
                     "builtin_interfaces/Time": [("int32", "sec"), ("uint32", "nanosec")],
                     "geometry_msgs/Quaternion": [("float64", "x"), ("float64", "y"), ("float64", "z"),
                                                  ("float64", "w")],
                     "geometry_msgs/Vector3": [("float64", "x"), ("float64", "y"), ("float64", "z")]}


def _msgdef_shape(text: str) -> dict[str | None, list[tuple[str, str]]]:
    out: dict[str | None, list[tuple[str, str]]] = {}
    name = None
    for section in text.split("=" * 80):
        lines = [line.split("#", 1)[0].strip() for line in section.strip().splitlines()]
        lines = [line for line in lines if line]
        if lines and lines[0].startswith("MSG:"):
            name, lines = lines[0].split()[1], lines[1:]
        fields = []
        for line in lines:
            parts = line.split()
            if len(parts) < 2 or "=" in parts[1]:
                continue  # a constant
            fields.append((parts[0], parts[1]))
        out[name] = fields
    return out


def _standard_shape(ch: _Channel, shape: list[tuple[str, str]]) -> bool:
    """The schema is the ROS 2 message as published (so the fixed CDR layout decodes it)."""
    if ch.schema_encoding != "ros2msg" or ch.encoding != "cdr":
        return False
    try:
        sections = _msgdef_shape(ch.msgdef.decode("utf-8"))
    except UnicodeDecodeError:
        return False
    if sections.get(None) != shape:
        return False
    return all(sections.get(dep) in (None, fields) for dep, fields in DEPENDENCY_SHAPES.items())


# the doubles of a message used: orientation x y z w and its covariance[0], angular velocity and its
# covariance[0], linear acceleration and its covariance[0]; a MagneticField's field
_USED_IMU = (0, 1, 2, 3, 4, 13, 14, 15, 16, 25, 26, 27, 28)
_USED_MAG = (0, 1, 2)


def _fixed_layout(buf, s: np.ndarray, e: np.ndarray, width: int, out: np.ndarray | None, stamp: np.ndarray
                  ) -> np.ndarray:
    """(mcap_blocks' name) `cdr_layout` of every double, or of the stamps alone (`out` None)."""
    return cdr_layout(buf, s, e, width, range(width), out, stamp)


def _generic_decoder(ch: _Channel, width: int, fail):
    """mcap-ros2-support's decoder for a schema of another form (ros2idl, big-endian CDR...): its
    fields taken by name; any error of the decoder or a missing field is one line."""
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory
    try:
        with contextlib.redirect_stderr(io.StringIO()):  # the parser prints its own traceback-ish line
            decoder = DecoderFactory().decoder_for(
                ch.encoding, Schema(id=0, name=ch.schema_name, encoding=ch.schema_encoding, data=ch.msgdef))
    except Exception as exc:  # noqa: BLE001 - the ROS 2 parser's errors (InvalidResourceName, ...)
        raise fail(f"{ch.topic}: its {ch.schema_name} schema cannot be read ({_one_line(exc)})") from None
    if decoder is None:
        raise fail(f"{ch.topic}: no decoder for encoding {ch.encoding!r} / {ch.schema_encoding!r}")

    def decode(data: bytes) -> tuple[list[float], float]:
        try:
            m = decoder(data)
            st = m.header.stamp
            stamp_s = (int(st.sec) * 1_000_000_000 + int(st.nanosec)) / 1e9
            if width == 37:
                o, g, a = m.orientation, m.angular_velocity, m.linear_acceleration
                values = [o.x, o.y, o.z, o.w, *m.orientation_covariance, g.x, g.y, g.z,
                          *m.angular_velocity_covariance, a.x, a.y, a.z, *m.linear_acceleration_covariance]
            else:
                f = m.magnetic_field
                values = [f.x, f.y, f.z, *m.magnetic_field_covariance]
            if len(values) != width:
                raise ValueError(f"{len(values)} values where the message has {width}")
            return [float(v) for v in values], stamp_s
        except Exception as exc:  # noqa: BLE001 - a message the schema does not describe
            raise fail(f"{ch.topic}: a message does not decode as {ch.schema_name} ({_one_line(exc)})") from None
    return decode


def _microtesla(field_T: np.ndarray) -> np.ndarray:
    """Tesla -> uT (k x 3): the short decimal back where one round-trips (a real sensor's values),
    else the product (within one unit in the last place). A reading repeated in the next rows (a
    magnetometer slower than the IMU) is converted once."""
    field_T = np.ascontiguousarray(field_T, dtype=np.float64)
    if field_T.ndim == 2 and len(field_T) > 1:
        bits = field_T.view(np.int64)  # (bits: -0.0 and 0.0 stay apart)
        new = np.ones(len(field_T), dtype=bool)
        new[1:] = (bits[1:] != bits[:-1]).any(axis=1)
        if not new.all():
            return _microtesla_each(field_T[new])[np.cumsum(new) - 1]
    return _microtesla_each(field_T)


def _microtesla_each(field_T: np.ndarray) -> np.ndarray:
    value = field_T * UT_PER_T
    out = value.copy()
    todo = np.flatnonzero(np.isfinite(value))
    flat_v, flat_t, flat_o = value.reshape(-1), field_T.reshape(-1), out.reshape(-1)
    for decimals in range(16):
        if not len(todo):
            break
        short = np.round(flat_v[todo], decimals)
        hit = short / UT_PER_T == flat_t[todo]
        flat_o[todo[hit]] = short[hit]
        todo = todo[~hit]
    return out


def refused_rows(t, accel, gyro, mag, q) -> np.ndarray:
    """Rows no sensor could have produced: non-finite or out-of-range values, or nothing to play."""
    with np.errstate(invalid="ignore", over="ignore"):
        bad = ~np.isfinite(t)
        for v, limit in ((accel, ACCEL_LIMIT_MPS2), (gyro, GYRO_LIMIT_RADPS), (mag, MAG_LIMIT_UT)):
            absent = np.isnan(v).all(axis=1)
            bad |= ~absent & ~(np.abs(v) <= limit).all(axis=1)
        absent_q = np.isnan(q).all(axis=1)
        norm = np.sqrt((q * q).sum(axis=1))
        bad |= ~absent_q & ~((norm >= QUAT_NORM_MIN) & (norm <= QUAT_NORM_MAX))
        raw = ~np.isnan(accel).all(axis=1) & ~np.isnan(gyro).all(axis=1)
        bad |= ~raw & absent_q
    return bad


class McapRows:
    """Iterates (ImuSample, q or None) over an MCAP's IMU topic (see `read_imu`), in log-time order.
    `stopped` says why reading ended early (a cut-off file), `messages` counts what was read."""

    def __init__(self, path: str | os.PathLike, topic: str | None = None) -> None:
        self.path = Path(path)
        self.topic = topic
        self.messages = 0
        self.stopped: str | None = None
        self.complete = False
        self.notes: list[str] = []
        try:
            self.size = self.path.stat().st_size
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot open: {exc.strerror}") from None
        self._done = False

    def position(self) -> int:
        return self.size if self._done else 0

    def close(self) -> None:
        pass

    def __enter__(self) -> "McapRows":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __iter__(self):
        from ..sample import ImuSample

        imu = read_imu(self.path, self.topic)
        self._done = True
        self.messages, self.stopped, self.notes = imu.messages, imu.stopped, imu.notes
        self.complete = imu.stopped is None
        for t, a, g, m, q in zip(imu.t_s.tolist(), imu.accel_mps2.tolist(), imu.gyro_radps.tolist(),
                                 imu.mag_uT.tolist(), imu.quat.tolist()):
            accel = None if a[0] != a[0] else tuple(a)
            gyro = None if g[0] != g[0] else tuple(g)
            quat = None if q[0] != q[0] else tuple(q)
            yield ImuSample(t_s=t, accel_mps2=accel, gyro_radps=gyro, mag_uT=None if m[0] != m[0] else tuple(m),
                            quat=quat if accel is None and gyro is None else None), quat
