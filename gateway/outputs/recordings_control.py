"""One stream's dashboard recordings: the `record` / `replay` / `live` control messages and the
`recording` broadcast.

- `recording` messages (on start, on stop, once a second while running): the operator's carry the
  name, duration, rows and bytes; a viewer's say only `running` or `stopped`.

The directory is `recordings_dir.py`, the HTTP routes `recordings_http.py`.
"""

from __future__ import annotations

import asyncio
import re
import time
from pathlib import Path
from typing import Any

from ..serve import wire
from .csv_recording import RecordingError
from ..serve.redact import public_text
from .markers import MarkedRecorder, markable
from .recordings_dir import FORMATS, RecordingsDir
from ..stream_feature import StreamFeature

TICK_S = 1.0  # a running recording is announced this often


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
        """name, duration_s, rows, bytes (the file as the OS has it now), markers (dropped so far)."""
        try:
            size = self.path.stat().st_size
        except OSError:
            size = None
        marked = markable(self.recorder)
        return {"name": self.name, "format": self.format, "duration_s": round(time.monotonic() - self.started, 3),
                "rows": self.rows, "bytes": size, "markers": 0 if marked is None else len(marked.markers)}


class RecordingsControl(StreamFeature):
    """One stream's recording controls: `record`, `replay`, `live` (operator messages) and the
    `recording` broadcast; a stream feature (gateway/stream_feature.py)."""

    name = "recordings"

    def __init__(self, gateway, directory: RecordingsDir) -> None:
        self.gateway = gateway
        self.directory = directory
        self.session: RecordingSession | None = None
        self.live_spec = gateway.source.spec  # `live` goes back to this
        self.replaying: str | None = None  # the recording's name while one replays
        self._ticker: asyncio.Task | None = None
        self._stop_reason: str | None = None

    def controls(self):
        return {"record": self.handle_record, "replay": self.handle_replay, "live": self.handle_live}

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
                g.name, fmt, lambda path: MarkedRecorder(
                    open_recorder(path, False, pipeline=g.pipeline, source=g.source.describe())))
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
        if name in self.running_entries():
            return _error("recording", "that recording is still being written; stop it first")
        topic = request.get("topic")
        if topic is not None and not (isinstance(topic, str) and TOPIC.fullmatch(topic) and path.suffix == ".mcap"):
            return _error("bad-value", '"topic" must be one of the MCAP\'s IMU topics, like "/imu"')
        reply = self._switch_source(f"replay:{path}{'#' + topic if topic else ''}@1")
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
        """A session closed: by stop, by a write error (Stream._stop_recording) or at shutdown."""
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
        """The recordings this stream writes in the directory: the dashboard's session, or a
        `--record FILE` that is inside it (listed running, never deleted while written)."""
        session = self.session
        if session is not None:
            return {session.name: {"name": session.name, "start": round(session.start_unix_s, 3),
                                   "duration_s": round(time.monotonic() - session.started, 3), "rows": session.rows,
                                   "bytes": session.figures()["bytes"], "format": session.format, "running": True}}
        recorder = self.gateway.recorder
        path = getattr(recorder, "path", None)
        if recorder is None or path is None or not self.directory.holds(Path(path)):
            return {}
        try:
            size = Path(path).stat().st_size
        except OSError:
            size = None
        name = Path(path).name
        return {name: {"name": name, "start": None, "duration_s": None, "rows": getattr(recorder, "rows", None),
                       "bytes": size, "format": Path(path).suffix[1:], "running": True}}


def send_by_role(gateway, operator_message: dict[str, Any], viewer_message: dict[str, Any]) -> None:
    """The operator's version to the operator's connections, the viewers' to the viewers."""
    gateway.hub.publish(operator_message, for_viewers=viewer_message)


TOPIC = re.compile(r"/[A-Za-z0-9_/]{1,200}")  # a ROS 2 topic name (no "@", "#" or spaces)


def _error(code: str, detail: str) -> dict[str, Any]:
    return wire.error(code, detail)

