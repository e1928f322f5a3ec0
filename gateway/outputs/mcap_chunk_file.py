"""An MCAP file written a whole chunk at a time: the caller hands in a chunk's records (bytes, laid
out by `mcap_rows`) with each channel's (log times, offsets) of its messages; this writes the
container around them with the `mcap` library's record classes (Header, Chunk, ChunkIndex,
Schema, Channel, Statistics, DataEnd, SummaryOffset, Footer): zstd chunks with their CRC, a
Message Index per channel after each chunk, and a summary (schemas, channels, statistics, chunk
indexes, summary offsets) with its CRC, as the `mcap` writer and foxglove-sdk's write them.

Chunks are compressed (zstandard, its default level 3, as both those writers use) in worker
threads while the caller lays out the next one (zstd and crc32 release the GIL); they are written
in order, at most IN_FLIGHT of them held at once (bounded memory)."""

from __future__ import annotations

import os
import struct
import threading
import zlib
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from typing import BinaryIO, Callable

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, McapRecord, Schema, Statistics,
                          SummaryOffset)

MAGIC = b"\x89MCAP0\r\n"
COMPRESSION = "zstd"
IN_FLIGHT = 3  # chunks being compressed or waiting to be written
_INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])


def records(*items: McapRecord) -> bytes:
    """Records (the library's classes) as bytes."""
    builder = RecordBuilder()
    for item in items:
        item.write(builder)
    return builder.end()


def message_index(channel: int, log_times: np.ndarray, offsets: np.ndarray) -> bytes:
    """A Message Index record (what `mcap.records.MessageIndex.write` writes, built in numpy)."""
    entries = np.empty(len(log_times), dtype=_INDEX_ENTRY)
    entries["log_time"] = log_times
    entries["offset"] = offsets
    body = entries.tobytes()
    return struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 6 + len(body), channel, len(body)) + body


_THREAD = threading.local()


def _made_chunk(make: Callable[[], tuple]) -> tuple | None:
    """(worker thread) A chunk's records made and compressed (one compressor kept per worker), its
    CRC, size and time span; None if it holds no message."""
    data, index = make()
    index = {cid: (times, at) for cid, (times, at) in index.items() if len(times)}
    if not index:
        return None
    compressor = getattr(_THREAD, "zstd", None)
    if compressor is None:
        import zstandard
        compressor = _THREAD.zstd = zstandard.ZstdCompressor()
    start = min(int(times.min()) for times, _ in index.values())
    end = max(int(times.max()) for times, _ in index.values())
    return compressor.compress(data), zlib.crc32(data), len(data), start, end, index


class ChunkFile:
    """Writes an MCAP to `file` (binary, at its start). `declare(schema, channel)` a channel before
    the first chunk holding its messages (its Schema and Channel records go into that chunk: the
    caller puts `declared_records` at the chunk's start); `add_chunk(...)`; `finish()`."""

    def __init__(self, file: BinaryIO, profile: str, library: str, workers: int | None = None) -> None:
        self._file = file
        self._pos = 0
        self._crc = 0
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._counts: dict[int, int] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._start_ns: int | None = None
        self._end_ns = 0
        self._pool = ThreadPoolExecutor(max_workers=workers or min(2, os.cpu_count() or 1),
                                        thread_name_prefix="mcap-zstd")
        self._pending: deque[tuple[Future, int]] = deque()
        self.written_rows = self.written_bytes = 0  # rows and uncompressed bytes of the chunks written
        self._write(MAGIC + records(Header(profile=profile, library=library)))

    def _write(self, data) -> None:
        self._file.write(data)
        self._crc = zlib.crc32(data, self._crc)
        self._pos += len(data)

    def declared(self, channel_id: int) -> bool:
        return channel_id in self._channels

    def declare(self, schema: Schema, channel: Channel) -> bytes:
        """Registers a channel (and its schema, once); returns their records, for the chunk that
        holds the channel's first message."""
        out = b""
        if schema.id not in self._schemas:
            self._schemas[schema.id] = schema
            out += records(schema)
        self._channels[channel.id] = channel
        self._counts[channel.id] = 0
        return out + records(channel)

    def add_chunk(self, data, index: dict[int, tuple[np.ndarray, np.ndarray]]) -> None:
        """One chunk: its records (`data`, bytes-like) and per channel the log times and offsets
        (in `data`) of its messages, in the order they come."""
        self.add_chunk_job(lambda: (data, index), 0)

    def add_chunk_job(self, make: Callable[[], tuple], rows: int) -> None:
        """One chunk made by `make()` in a worker thread: (records, index) as `add_chunk` takes
        them (an empty index: no chunk). `rows`: what it holds, counted in `written_rows`."""
        self._pending.append((self._pool.submit(_made_chunk, make), rows))
        while len(self._pending) >= IN_FLIGHT:
            self._write_next()

    def _write_next(self) -> None:
        future, rows = self._pending.popleft()
        made = future.result()
        if made is None:
            return
        compressed, crc, size, start, end, index = made
        self.written_rows += rows
        self.written_bytes += size
        chunk_start = self._pos
        self._write(records(Chunk(compression=COMPRESSION, data=compressed, message_start_time=start,
                                  message_end_time=end, uncompressed_crc=crc, uncompressed_size=size)))
        chunk_length = self._pos - chunk_start
        offsets = {}
        index_start = self._pos
        for cid, (times, at) in index.items():
            if not len(times):
                continue
            offsets[cid] = self._pos
            self._write(message_index(cid, times, at))
            self._counts[cid] += len(times)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_start,
            chunk_length=chunk_length, message_index_offsets=offsets, message_index_length=self._pos - index_start,
            compression=COMPRESSION, compressed_size=len(compressed), uncompressed_size=size))
        self._start_ns = start if self._start_ns is None else min(self._start_ns, start)
        self._end_ns = max(self._end_ns, end)

    def finish(self) -> None:
        """The chunks still in flight, the data end, the summary and the footer."""
        while self._pending:
            self._write_next()
        self._pool.shutdown()
        self._write(records(DataEnd(data_section_crc=self._crc)))
        summary_start = self._pos
        groups: list[tuple[int, bytes]] = [
            (Opcode.SCHEMA, records(*self._schemas.values())),
            (Opcode.CHANNEL, records(*self._channels.values())),
            (Opcode.STATISTICS, records(Statistics(
                message_count=sum(self._counts.values()), schema_count=len(self._schemas),
                channel_count=len(self._channels), attachment_count=0, metadata_count=0,
                chunk_count=len(self._chunk_indexes), message_start_time=self._start_ns or 0,
                message_end_time=self._end_ns, channel_message_counts=dict(self._counts)))),
            (Opcode.CHUNK_INDEX, records(*self._chunk_indexes)),
        ]
        summary, offsets, at = b"", [], summary_start
        for opcode, data in groups:
            if data:
                offsets.append(SummaryOffset(group_opcode=opcode, group_start=at, group_length=len(data)))
                summary += data
                at += len(data)
        summary_offset_start = at
        summary += records(*offsets)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, summary_offset_start),
                         zlib.crc32(summary))
        self._file.write(summary + records(Footer(summary_start=summary_start,
                                                  summary_offset_start=summary_offset_start,
                                                  summary_crc=crc)) + MAGIC)

    def abort(self) -> None:
        """Stops without finishing the file (the caller removes it)."""
        for future, *_ in self._pending:
            future.cancel()
        self._pending.clear()
        self._pool.shutdown(wait=True, cancel_futures=True)
