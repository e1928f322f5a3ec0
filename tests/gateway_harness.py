"""Runs a stream in-process on a free loopback port (put together as the command line does,
gateway/assemble.py, and served by a `Server`), for async tests with a real client; and the
small waits those tests share (a condition, a control message's answer, a handshake's outcome)."""

from __future__ import annotations

import asyncio
import contextlib
import json
import threading
import time
from pathlib import Path

from websockets.asyncio.client import connect
from websockets.exceptions import InvalidStatus

from conftest import timeout_s

from gateway.assemble import assemble_stream
from gateway.serve.hub import Hub
from gateway.calibration.live import LiveCalibration
from gateway.serve.server import Server


@contextlib.asynccontextmanager
async def running_gateway(source, filter_name="complementary", recorder=None, hub=None, calibration_dir=None,
                          access=None, max_viewers=200, ssl_context=None, admission=None, recordings_dir=None,
                          features=(), noise_settings=None, calibration=None):
    """Yields the running stream (with `url`, `http_url`, `port` and its `server`).
    calibration_dir: run with live calibration, its files in that directory (device "test");
    recordings_dir: the dashboard's recordings go there; features: callables stream -> StreamFeature
    added before the port is bound (started with it, like --foxglove's); noise_settings: a device's
    noise settings as loaded (gateway/calibration/noise_settings.py); calibration: a LiveCalibration
    made by the test (publishing to `hub`), as the command line loads a device's."""
    hub = hub or Hub()
    if calibration_dir is not None:
        calibration = LiveCalibration("test", Path(calibration_dir) / "test.json", None, hub.publish)
    gateway = assemble_stream(source, filter_name=filter_name, hub=hub, calibration=calibration,
                              recordings_dir=recordings_dir, recorder=recorder, noise_settings=noise_settings)
    for make in features:
        gateway.add_feature(make(gateway))
    server = Server([gateway], access=access, admission=admission, max_viewers=max_viewers)
    ready: asyncio.Future[int] = asyncio.get_running_loop().create_future()
    task = asyncio.create_task(server.run("127.0.0.1", 0, on_ready=ready.set_result, ssl_context=ssl_context))
    try:
        port = await asyncio.wait_for(ready, timeout_s(10))
        secure = "s" if ssl_context is not None else ""
        gateway.server = server
        gateway.port = port
        gateway.url = f"ws{secure}://127.0.0.1:{port}/ws"
        gateway.http_url = f"http{secure}://127.0.0.1:{port}"
        yield gateway
    finally:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task


class GatewayThread:
    """An in-process gateway on its own event loop in a thread, for the browser tests (their main thread
    belongs to Playwright). `make_source()` gives its source; a subclass's `serving(gateway)` runs once
    it listens (the default waits for `close()`)."""

    def __init__(self, make_source) -> None:
        self.make_source = make_source
        self.ready = threading.Event()
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_until_complete, args=(self._main(),), daemon=True)
        self.thread.start()
        if not self.ready.wait(timeout_s(20)):
            raise RuntimeError("the gateway did not start")

    async def _main(self) -> None:
        self._stop = asyncio.Event()
        async with running_gateway(self.make_source()) as gateway:
            self.gateway = gateway
            await self.serving(gateway)

    async def serving(self, gateway) -> None:
        self.ready.set()
        await self._stop.wait()

    def close(self) -> None:
        self.loop.call_soon_threadsafe(self._stop.set)
        self.thread.join(timeout_s(20))


def samples_of(message: dict) -> list[dict]:
    if message["type"] == "sample":
        return [message]
    if message["type"] == "samples":
        return message["samples"]
    return []


async def samples_from(ws, count: int, timeout: float = 10.0) -> tuple[list[dict], list[dict]]:
    """(samples, other messages) read from an open client until `count` samples arrived (timeout scaled)."""
    samples, others = [], []
    async with asyncio.timeout(timeout_s(timeout)):
        while len(samples) < count:
            message = json.loads(await ws.recv())
            got = samples_of(message)
            samples += got
            if not got:
                others.append(message)
    return samples, others


async def collect_samples(url: str, count: int, timeout: float = 10.0) -> tuple[dict, list[dict], list[dict]]:
    """(hello, samples, other messages) from a fresh client until `count` samples arrived (timeout scaled)."""
    async with connect(url, open_timeout=timeout_s(10)) as ws:
        hello = json.loads(await asyncio.wait_for(ws.recv(), timeout_s(timeout)))
        samples, others = await samples_from(ws, count, timeout)
    return hello, samples, others


async def wait_until(predicate, timeout: float = 10.0, what: str = "condition") -> None:
    """Polls `predicate` (cheap, on the test's loop) until it holds; fails after `timeout` (scaled)."""
    deadline = time.monotonic() + timeout_s(timeout)
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        await asyncio.sleep(0.02)


async def ask(ws, request: dict, timeout: float = 10.0) -> tuple[dict, list[dict]]:
    """Sends a control message; (its ack or error, the other messages that came meanwhile)."""
    await ws.send(json.dumps(request))
    others = []
    async with asyncio.timeout(timeout_s(timeout)):
        while True:
            message = json.loads(await ws.recv())
            if message["type"] in ("ack", "error"):
                return message, others
            others.append(message)


async def status_of(url: str, **kw) -> dict | int:
    """The hello of a fresh connection, or the HTTP status that refused it."""
    try:
        async with connect(url, open_timeout=timeout_s(5), **kw) as ws:
            return json.loads(await ws.recv())
    except InvalidStatus as exc:
        return exc.response.status_code


async def events_until(source, done, timeout: float = 10.0) -> list:
    """A source's events, in order, up to and including the first one for which `done(events)` holds
    (timeout scaled); the event stream is closed afterwards."""
    events: list = []
    stream = source.events()
    try:
        async with asyncio.timeout(timeout_s(timeout)):
            async for event in stream:
                events.append(event)
                if done(events):
                    break
    finally:
        await stream.aclose()
    return events


async def next_message(ws, predicate, timeout: float = 10.0) -> dict:
    """The next message from an open client for which `predicate` holds (timeout scaled)."""
    async with asyncio.timeout(timeout_s(timeout)):
        while True:
            message = json.loads(await ws.recv())
            if predicate(message):
                return message
