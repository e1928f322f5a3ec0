"""An iterator's next items made in a worker thread while the caller works on the current one:
`gateway export` parses (pyarrow) or decompresses (zstd) the next block of a recording while it
encodes and writes this one; both release the GIL, so on two cores the two overlap.

The items come in order; an exception the iterator raises comes out of the caller's next() at the
point it was raised, with nothing after it. At most `depth` items are held (bounded memory).
Closing (or leaving a `with`) stops the worker at its next item."""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterator
from typing import Generic, TypeVar

T = TypeVar("T")
_DONE = object()


class ReadAhead(Generic[T]):
    def __init__(self, items: Iterator[T], depth: int = 2) -> None:
        self._items = items
        self._queue: queue.Queue = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._worker = threading.Thread(target=self._run, name="read-ahead", daemon=True)
        self._worker.start()

    def _run(self) -> None:
        try:
            for item in self._items:
                if not self._put((item, None)):
                    return
        except BaseException as exc:  # noqa: BLE001 - handed to the caller, raised there
            self._put((_DONE, exc))
            return
        self._put((_DONE, None))

    def _put(self, entry) -> bool:
        while not self._stop.is_set():
            try:
                self._queue.put(entry, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def __iter__(self) -> "ReadAhead[T]":
        return self

    def __next__(self) -> T:
        item, exc = self._queue.get()
        if item is _DONE:
            self._queue.put((_DONE, None))  # (a later next() ends too)
            if exc is not None:
                raise exc
            raise StopIteration
        return item

    def close(self) -> None:
        self._stop.set()
        self._worker.join()

    def __enter__(self) -> "ReadAhead[T]":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
