"""Recordings made from the dashboard: the directory, the `record` / `replay` / `live` control
messages, the `recording` broadcast and the operator's `/recordings` HTTP routes.

- The directory is `--recordings-dir`, by default `$XDG_DATA_HOME/imuscope/recordings` (or
  `~/.local/share/imuscope/recordings`); it is created when the first recording starts.
- The gateway names each file `YYYYMMDD-HHMMSS-STREAM.csv` (`.mcap` when asked; local time) and
  never overwrites one: a taken name gets `-2`, `-3`...
- A name from a client is only ever a plain name: RECORDING_NAME, directly in the directory, a
  regular file (a symlink is refused, whatever it points at), `.csv` or `.mcap`. Nothing else
  is listed, downloaded, deleted or replayed.
- `recording` messages (on start, on stop, once a second while running): the operator's carry the
  name, duration, rows and bytes; a viewer's say only `running` or `stopped`.
- `/recordings` (operator only: 401 without a valid token, 403 for a viewer token when shared):
  GET the list, GET / HEAD `/recordings/NAME` a download (one byte range allowed), DELETE
  `/recordings/NAME`. The file work runs in a thread: the stream goes on meanwhile.
"""

from __future__ import annotations

import asyncio
import http
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import unquote

from websockets.datastructures import Headers
from websockets.http11 import Request, Response

from ..serve import wire
from ..serve.access import OPERATOR, token_of
from .csv_row import SENSOR_COLUMNS, CellError, parse_number
from ..serve.http_routes import byte_range, shown
from .csv_recording import RecordingError
from ..serve.redact import public_text

FORMATS = {"csv": ".csv", "mcap": ".mcap"}
CONTENT_TYPES = {".csv": "text/csv; charset=us-ascii", ".mcap": "application/octet-stream"}
RECORDING_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,199}\.(?:csv|mcap)")
NAME_TIME = re.compile(r"(\d{8}-\d{6})-")
TICK_S = 1.0  # a running recording is announced this often
# One response is built whole in memory and written by the event loop: 60 MiB held the stream for
# ~0.12 s, 298 MiB for ~1.2 s (measured). A larger file goes in byte ranges (curl -r) of this much.
MAX_DOWNLOAD_BYTES = 64 << 20
TAIL_BYTES = 8192  # the last row's time is read from this many last bytes
ROUTE = "/recordings"
TEXT = "text/plain; charset=utf-8"


def default_recordings_dir(env: dict[str, str] | None = None) -> Path:
    """`$XDG_DATA_HOME/imuscope/recordings`, else `~/.local/share/imuscope/recordings`."""
    env = os.environ if env is None else env
    base = env.get("XDG_DATA_HOME", "")
    root = Path(base) if base and Path(base).is_absolute() else Path.home() / ".local" / "share"
    return root / "imuscope" / "recordings"


def recording_name(stream: str, fmt: str, when: float, suffix_number: int = 1) -> str:
    """`YYYYMMDD-HHMMSS-STREAM.csv` (local time), with `-N` before the extension from N = 2."""
    safe = re.sub(r"[^A-Za-z0-9_-]", "_", stream)[:40] or "stream"
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(when))
    counter = "" if suffix_number == 1 else f"-{suffix_number}"
    return f"{stamp}-{safe}{counter}{FORMATS[fmt]}"


@dataclass
class _Summary:
    """What a finished CSV file says about itself, cached by (size, mtime)."""
    key: tuple[int, int]
    rows: int
    first_t: float | None
    last_t: float | None


@dataclass
class RecordingsDir:
    """The directory: new names, safe look-ups, the listing, delete."""
    root: Path
    _summaries: dict[str, _Summary] = field(default_factory=dict)

    def create_recorder(self, stream: str, fmt: str, opener, when: float | None = None):
        """A recorder on a new file (`opener(path)` creates it exclusively), named after `when`
        (default: now); the first free name."""
        self.root.mkdir(parents=True, exist_ok=True)
        when = time.time() if when is None else when
        for n in range(1, 1000):
            path = self.root / recording_name(stream, fmt, when, n)
            if path.exists() or path.is_symlink():
                continue
            try:
                return opener(path)
            except RecordingError:
                if not (path.exists() or path.is_symlink()):  # not a race with another writer
                    raise
        raise RecordingError(f"{self.root}: no free name for a recording of {stream!r}")

    def find(self, name: str) -> Path | None:
        """The file for a client's `name`, or None: only a plain name (RECORDING_NAME) of a regular
        file directly inside the directory; a symlink is refused even if it points inside."""
        if not isinstance(name, str) or not RECORDING_NAME.fullmatch(name):
            return None
        path = self.root / name
        try:
            if not path.is_file() or path.is_symlink():
                return None
            if path.resolve().parent != self.root.resolve():
                return None
        except OSError:
            return None
        return path

    def listing(self, running: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
        """Every recording, newest first: name, start (unix s), duration_s, rows, bytes, format,
        running. `running` maps the names being written to their live figures."""
        entries = []
        try:
            names = sorted(os.listdir(self.root), reverse=True)
        except FileNotFoundError:
            return []
        for name in names:
            path = self.find(name)
            if path is not None:
                entries.append(running.get(name) or self._finished_entry(name, path))
        self._summaries = {k: v for k, v in self._summaries.items() if any(e["name"] == k for e in entries)}
        return entries

    def _finished_entry(self, name: str, path: Path) -> dict[str, Any]:
        stat = path.stat()
        fmt = path.suffix[1:]
        rows = duration = None
        if fmt == "csv":
            summary = self._csv_summary(name, path, stat)
            rows = summary.rows
            if summary.first_t is not None and summary.last_t is not None:
                duration = round(max(0.0, summary.last_t - summary.first_t), 3)
        else:
            rows, duration = _mcap_summary(path)
        return {"name": name, "start": _start_of(name), "duration_s": duration, "rows": rows,
                "bytes": stat.st_size, "format": fmt, "running": False}

    def _csv_summary(self, name: str, path: Path, stat: os.stat_result) -> _Summary:
        key = (stat.st_size, stat.st_mtime_ns)
        cached = self._summaries.get(name)
        if cached is None or cached.key != key:
            cached = self._summaries[name] = _read_csv_summary(path, key)
        return cached

    def delete(self, name: str) -> bool:
        path = self.find(name)
        if path is None:
            return False
        path.unlink()
        self._summaries.pop(name, None)
        return True


def _start_of(name: str) -> float | None:
    """When a recording started (unix s): from the gateway's name, else None."""
    match = NAME_TIME.match(name)
    if match is None:
        return None
    try:
        return time.mktime(time.strptime(match.group(1), "%Y%m%d-%H%M%S"))
    except (ValueError, OverflowError):
        return None


def _first_cell_time(line: bytes) -> float | None:
    """The row's time (its first cell, `csv_row`), or None if it holds none."""
    try:
        return parse_number(line.split(b",", 1)[0].decode("ascii"), SENSOR_COLUMNS[0])
    except (CellError, UnicodeDecodeError):
        return None


def _read_csv_summary(path: Path, key: tuple[int, int]) -> _Summary:
    """Rows (complete lines after the header), first and last row times; a cut-off last line and
    comment lines do not count as rows' times."""
    lines = 0
    first_t = None
    with open(path, "rb") as f:
        head = f.readline()
        lines += head.endswith(b"\n")
        second = f.readline()
        if second.endswith(b"\n"):
            lines += 1
            first_t = _first_cell_time(second)
        while chunk := f.read(1 << 20):
            lines += chunk.count(b"\n")
        f.seek(max(0, key[0] - TAIL_BYTES))
        tail = f.read().split(b"\n")
    complete = [line for line in tail[:-1] if line and not line.startswith(b"#")]
    last_t = _first_cell_time(complete[-1]) if complete and lines >= 2 else None
    return _Summary(key, max(0, lines - 1), first_t, last_t)


def _mcap_summary(path: Path) -> tuple[int | None, float | None]:
    """(rows, duration_s) from an MCAP's summary section (None, None for a cut-off file)."""
    try:
        from mcap.reader import make_reader
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except Exception:  # noqa: BLE001 - a cut-off or foreign file: the listing says "unknown"
        return None, None
    if summary is None or summary.statistics is None:
        return None, None
    stats = summary.statistics
    imu = [cid for cid, channel in summary.channels.items() if channel.topic == "/imu"]
    rows = sum(stats.channel_message_counts.get(cid, 0) for cid in imu)
    duration = (stats.message_end_time - stats.message_start_time) / 1e9 if rows else 0.0
    return rows, round(duration, 3)


# -- one recording while it runs ------------------------------------------------------------------

class RecordingSession:
    """The gateway's recorder while a dashboard recording runs: passes rows on to the real recorder
    and tells `on_close` once when it ends, whoever ends it (stop, a write error, shutdown)."""

    def __init__(self, recorder, fmt: str, on_close) -> None:
        self.recorder = recorder
        self.name = recorder.path.name
        self.format = fmt
        self.started = time.monotonic()
        self.start_unix_s = time.time()
        self.closed = False
        self._on_close = on_close

    @property
    def path(self) -> Path:
        return self.recorder.path

    @property
    def rows(self) -> int:
        return self.recorder.rows

    def write(self, raw, q, message=None) -> None:
        self.recorder.write(raw, q, message)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self.recorder.close()
        finally:
            self._on_close(self)

    def figures(self) -> dict[str, Any]:
        """name, duration_s, rows, bytes (the file as the OS has it now)."""
        try:
            size = self.path.stat().st_size
        except OSError:
            size = None
        return {"name": self.name, "format": self.format, "duration_s": round(time.monotonic() - self.started, 3),
                "rows": self.rows, "bytes": size}


class RecordingsControl:
    """One stream's recording controls: `record`, `replay`, `live` (operator messages) and the
    `recording` broadcast. `attach` creates it and registers the messages."""

    def __init__(self, gateway, directory: RecordingsDir) -> None:
        self.gateway = gateway
        self.directory = directory
        self.session: RecordingSession | None = None
        self.live_spec = gateway.source.spec  # `live` goes back to this
        self.replaying: str | None = None  # the recording's name while one replays
        self._ticker: asyncio.Task | None = None
        self._stop_reason: str | None = None

    # -- control messages ----------------------------------------------------------------------
    def handle_record(self, request: dict[str, Any]) -> dict[str, Any]:
        action, fmt = request.get("action"), request.get("format", "csv")
        if not isinstance(action, str) or action not in ("start", "stop"):
            return _error("bad-value", '"action" must be "start" or "stop"')
        if action == "stop":
            return self.stop()
        if not isinstance(fmt, str) or fmt not in FORMATS:
            return _error("bad-value", f'"format" must be one of {", ".join(FORMATS)}')
        return self.start(fmt)

    def start(self, fmt: str) -> dict[str, Any]:
        if self.gateway.recorder is not None:
            return _error("recording", f"already recording ({self.gateway.recorder.path.name}); stop it first")
        from .mcap_recording import open_recorder
        g = self.gateway
        try:
            recorder = self.directory.create_recorder(
                g.name, fmt, lambda path: open_recorder(path, False, pipeline=g.pipeline, source=g.source.describe()))
        except (RecordingError, OSError) as exc:
            return _error("recording", f"cannot start a recording: {public_text(exc)}")
        self.session = RecordingSession(recorder, fmt, self._ended)
        self._stop_reason = None
        g.recorder, g.recording_error = self.session, None
        self._ticker = asyncio.get_running_loop().create_task(self._announce_while_running(self.session))
        return wire.ack("record", action="start", name=self.session.name, format=fmt, from_seq=g.pipeline.next_seq)

    def stop(self, reason: str | None = None) -> dict[str, Any]:
        """Stops the running recording (the dashboard's or --record's); every row written is kept."""
        g = self.gateway
        recorder = g.recorder
        if recorder is None:
            return _error("recording", "no recording is running")
        g.recorder = None
        self._stop_reason = reason
        figures = recorder.figures() if isinstance(recorder, RecordingSession) else {"name": recorder.path.name}
        try:
            recorder.close()
        except OSError as exc:
            g.recording_error = f"recording to {recorder.path} stopped: {exc}"
        if not isinstance(recorder, RecordingSession):
            self._publish({"state": "stopped", **figures, "error": None})
        return wire.ack("record", action="stop", **figures, from_seq=g.pipeline.next_seq)

    def handle_replay(self, request: dict[str, Any]) -> dict[str, Any]:
        name = request.get("name")
        path = self.directory.find(name) if isinstance(name, str) else None
        if path is None:
            return _error("bad-value", f"no recording named {public_text(str(name), 60)!r}")
        if self.session is not None and self.session.name == name:
            return _error("recording", "that recording is still being written; stop it first")
        reply = self._switch_source(f"replay:{path}@1")
        if reply is None:
            self.replaying = name
            return wire.ack("replay", name=name)
        return reply

    def handle_live(self, request: dict[str, Any]) -> dict[str, Any]:
        if self.replaying is None:
            return wire.ack("live", source=self.live_spec_public())
        reply = self._switch_source(self.live_spec)
        if reply is None:
            self.replaying = None
            return wire.ack("live", source=self.live_spec_public())
        return reply

    def live_spec_public(self) -> str:
        return public_text(self.live_spec)

    def _switch_source(self, spec: str) -> dict[str, Any] | None:
        """Opens `spec` and makes it the stream's source (None), or the error. A running recording
        stops first: one file holds one source's samples."""
        from ..sources import SourceError, open_source
        try:
            source, _ = open_source(spec)
        except SourceError as exc:
            return _error("recording", f"cannot open it: {public_text(exc)}")
        if self.gateway.recorder is not None:
            self.stop("the stream's source changed")
        self.gateway.replace_source(source)
        return None

    # -- the `recording` broadcast -----------------------------------------------------------
    def _ended(self, session: RecordingSession) -> None:
        """A session closed: by stop, by a write error (Gateway._stop_recording) or at shutdown."""
        if self._ticker is not None and self._ticker is not asyncio.current_task():
            self._ticker.cancel()
        self._ticker = None
        if self.session is session:
            self.session = None
        error = self._stop_reason
        if error is None and self.gateway.recorder is None and self.gateway.recording_error:
            error = public_text(self.gateway.recording_error)
        self._publish({"state": "stopped", **session.figures(), "error": error})

    async def _announce_while_running(self, session: RecordingSession) -> None:
        try:
            while not session.closed:
                self._publish({"state": "running", **session.figures()})
                await asyncio.sleep(TICK_S)
        finally:  # cancelled at shutdown: the file is closed properly (an MCAP gets its summary)
            if not session.closed and self.gateway.recorder is session:
                self.gateway.recorder = None
                try:
                    session.close()
                except OSError:
                    pass

    def _publish(self, details: dict[str, Any]) -> None:
        """The operator's message with the figures; a viewer's with the state only."""
        send_by_role(self.gateway, wire.recording(**details), wire.recording(details["state"]))

    def running_entries(self) -> dict[str, dict[str, Any]]:
        session = self.session
        if session is None:
            return {}
        return {session.name: {"name": session.name, "start": round(session.start_unix_s, 3),
                               "duration_s": round(time.monotonic() - session.started, 3), "rows": session.rows,
                               "bytes": session.figures()["bytes"], "format": session.format, "running": True}}


def send_by_role(gateway, operator_message: dict[str, Any], viewer_message: dict[str, Any]) -> None:
    """The operator's version to the operator's connections, the viewers' to the viewers."""
    gateway.hub.publish(operator_message, for_viewers=viewer_message)


def attach(gateway, root: Path) -> RecordingsControl:
    """Gives `gateway` its recordings (directory `root`, shared by the port's streams) and registers
    the `record`, `replay` and `live` control messages."""
    control = RecordingsControl(gateway, RecordingsDir(Path(root)))
    gateway.recordings = control
    gateway.controls.update({"record": control.handle_record, "replay": control.handle_replay,
                             "live": control.handle_live})
    return control


# -- HTTP: /recordings -------------------------------------------------------------------------

def is_recordings_path(path: str) -> bool:
    return path == ROUTE or path.startswith(ROUTE + "/")


async def recordings_response(gateway, request: Request) -> Response:
    """The answer to a request for /recordings or /recordings/NAME (any method); never raises."""
    refusal = _refusal(gateway, request)
    if refusal is not None:
        return refusal
    control = getattr(gateway, "recordings", None)
    if control is None:
        return _text(http.HTTPStatus.NOT_FOUND, "this gateway keeps no recordings\n")
    path = request.path.split("?", 1)[0]
    if path in (ROUTE, ROUTE + "/"):
        return await _list_response(control, request.method)
    name = _name_in(path)
    if name is None:
        return _text(http.HTTPStatus.BAD_REQUEST, f"not a recording name: {shown(path[len(ROUTE) + 1:])}\n")
    try:
        if request.method in ("GET", "HEAD"):
            return await asyncio.to_thread(_download, control.directory, name, request)
        if request.method == "DELETE":
            return await asyncio.to_thread(_delete, control, name)
    except OSError as exc:
        return _text(http.HTTPStatus.INTERNAL_SERVER_ERROR, f"{name}: {exc.strerror or type(exc).__name__}\n")
    return _not_allowed("GET, HEAD, DELETE")


def _refusal(gateway, request: Request) -> Response | None:
    """401 without a valid token (shared), 403 for a viewer or a foreign page's Origin."""
    role = gateway.access.role(token_of(request.path))
    if role is None:
        return _text(http.HTTPStatus.UNAUTHORIZED, "the recordings are the operator's: open the operator link\n")
    if role != OPERATOR:
        return _text(http.HTTPStatus.FORBIDDEN, "the recordings are the operator's; this is a viewer link\n")
    if not gateway.access.origin_allowed(request.headers.get("Origin"), request.headers.get("Host")):
        return _text(http.HTTPStatus.FORBIDDEN, "origin not allowed\n")
    return None


def _name_in(path: str) -> str | None:
    """The NAME of /recordings/NAME, percent-decoded, if it is a plain recording name."""
    try:
        name = unquote(path[len(ROUTE) + 1:], errors="strict")
    except UnicodeDecodeError:
        return None
    return name if RECORDING_NAME.fullmatch(name) else None


def all_running(gateway) -> dict[str, dict[str, Any]]:
    """The recordings being written by any stream of this port."""
    running: dict[str, dict[str, Any]] = {}
    for stream in gateway.registry:
        control = getattr(stream, "recordings", None)
        if control is not None:
            running.update(control.running_entries())
    return running


async def _list_response(control: RecordingsControl, method: str) -> Response:
    if method not in ("GET", "HEAD"):
        return _not_allowed("GET, HEAD")
    running = all_running(control.gateway)
    try:
        entries = await asyncio.to_thread(control.directory.listing, running)
    except OSError as exc:
        return _text(http.HTTPStatus.INTERNAL_SERVER_ERROR, f"cannot list the recordings: {exc.strerror}\n")
    body = wire.dumps({"directory": str(control.directory.root), "recordings": entries}).encode()
    response = _response(http.HTTPStatus.OK, "application/json", body)
    if method == "HEAD":
        response.body = b""
    return response


def _download(directory: RecordingsDir, name: str, request: Request) -> Response:
    """200 with the whole file, or 206 with one byte range (416 outside it); a file over
    MAX_DOWNLOAD_BYTES only in ranges of at most that much."""
    path = directory.find(name)
    if path is None:
        return _text(http.HTTPStatus.NOT_FOUND, f"no recording named {name}\n")
    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        span = _requested_span(request.headers, size)
        if span == ():
            response = _text(http.HTTPStatus.REQUESTED_RANGE_NOT_SATISFIABLE, "the range is outside the file\n")
            response.headers["Content-Range"] = f"bytes */{size}"
            return response
        if span is None and size > MAX_DOWNLOAD_BYTES:
            return _text(http.HTTPStatus.NOT_IMPLEMENTED,
                         f"{name} is over {MAX_DOWNLOAD_BYTES >> 20} MiB: ask for byte ranges (curl -r) "
                         f"or copy it from {directory.root}\n")
        first, last = span if span is not None else (0, size - 1)
        last = min(last, first + MAX_DOWNLOAD_BYTES - 1)
        f.seek(first)
        body = f.read(last - first + 1) if request.method == "GET" else b""
    status = http.HTTPStatus.OK if span is None else http.HTTPStatus.PARTIAL_CONTENT
    response = _response(status, CONTENT_TYPES[path.suffix], body)
    response.headers["Content-Length"] = str(len(body) if request.method == "GET" else max(0, last - first + 1))
    response.headers["Content-Disposition"] = f'attachment; filename="{name}"'
    response.headers["Accept-Ranges"] = "bytes"
    if span is not None:
        response.headers["Content-Range"] = f"bytes {first}-{last}/{size}"
    return response


def _requested_span(headers: Headers, size: int):
    ranges = headers.get_all("Range")
    if len(ranges) != 1 or "If-Range" in headers:
        return None
    return byte_range(ranges[0], size)


def _delete(control: RecordingsControl, name: str) -> Response:
    if name in all_running(control.gateway):
        return _text(http.HTTPStatus.CONFLICT, f"{name} is being recorded: stop it first\n")
    if not control.directory.delete(name):
        return _text(http.HTTPStatus.NOT_FOUND, f"no recording named {name}\n")
    return _response(http.HTTPStatus.OK, "application/json", wire.dumps({"deleted": name}).encode())


def _not_allowed(allow: str) -> Response:
    response = _text(http.HTTPStatus.METHOD_NOT_ALLOWED, f"only {allow} here\n")
    response.headers["Allow"] = allow
    return response


def _error(code: str, detail: str) -> dict[str, Any]:
    return wire.error(code, detail)


def _text(status: http.HTTPStatus, text: str) -> Response:
    return _response(status, TEXT, text.encode())


def _response(status: http.HTTPStatus, content_type: str, body: bytes) -> Response:
    headers = Headers([("Content-Type", content_type), ("Content-Length", str(len(body))),
                       ("Cache-Control", "no-store"), ("X-Content-Type-Options", "nosniff")])
    return Response(status.value, status.phrase, headers, body)
