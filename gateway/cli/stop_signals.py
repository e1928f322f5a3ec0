"""Ctrl-C and SIGTERM end a command's main task, so its `finally` blocks run (a recording gets its
MCAP summary, the port is closed) on every OS.

POSIX: the event loop's own signal handlers. Windows' event loop has none
(`add_signal_handler` raises NotImplementedError): there `signal.signal` handlers (SIGINT, SIGTERM
and Windows' SIGBREAK, Ctrl-Break) hand the cancel to the loop with `call_soon_threadsafe`. A
signal that comes after the loop has closed raises KeyboardInterrupt, as Python's default does.
"""

from __future__ import annotations

import asyncio
import signal

STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGBREAK") if hasattr(signal, name))


def cancel_on_stop_signals(task: asyncio.Task, loop: asyncio.AbstractEventLoop) -> str:
    """Makes SIGINT/SIGTERM (and SIGBREAK where it exists) cancel `task`; returns how ("loop" or
    "signal.signal"). Call it from the main thread, inside the running loop."""
    try:
        for sig in STOP_SIGNALS:
            if sig != getattr(signal, "SIGBREAK", None):
                loop.add_signal_handler(sig, task.cancel)
        return "loop"
    except (NotImplementedError, RuntimeError):  # Windows' loop; (RuntimeError: not the main thread's)
        pass

    def on_signal(signum, frame) -> None:
        try:
            loop.call_soon_threadsafe(task.cancel)
        except RuntimeError:  # the loop is closed: stop as Python would
            raise KeyboardInterrupt from None

    for sig in STOP_SIGNALS:
        signal.signal(sig, on_signal)
    return "signal.signal"
