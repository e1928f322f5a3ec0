"""`GET /recordings/NAME/noise` (the operator's, like the other /recordings routes): the noise report
(gateway/analysis/noise_report.py) of a recording in the dashboard's recordings directory, as JSON, for
the dashboard's report page (web/noise.html). One report is computed at a time, in a thread (an hour at
400 Hz takes seconds: the stream goes on meanwhile). An HTTP answer must come within the port's open
timeout, so a report not ready within WAIT_S is answered 202 (`{"state": "computing"}`, Retry-After) and
goes on computing; the page asks again. The last few are kept while the file is unchanged. A recording
still being written is refused (409), one that cannot give a report is 422 with one line.
"""

from __future__ import annotations

import asyncio
import http
from collections import OrderedDict

from ..serve import wire

SUFFIX = "/noise"
KEPT_REPORTS = 4
WAIT_S = 2.0  # within the port's 5 s open timeout
_kept: OrderedDict[tuple, tuple[int, bytes]] = OrderedDict()  # file key -> (status, body)


def _file_key(directory, name: str) -> tuple | None:
    path = directory.find(name)
    if path is None:
        return None
    stat = path.stat()
    return name, stat.st_size, stat.st_mtime_ns


def is_noise_path(path: str) -> bool:
    return path.endswith(SUFFIX)


def _report_bytes(directory, name: str) -> tuple[int, bytes]:
    from ..analysis.noise_input import read_sensors
    from ..analysis.noise_report import NoiseReportError, noise_report
    from .csv_recording import RecordingError
    key = _file_key(directory, name)
    if key is None:
        return http.HTTPStatus.NOT_FOUND, f"no recording named {name}\n".encode()
    if key in _kept:
        return _kept[key]
    try:
        t_s, arrays = read_sensors(directory.find(name))
        answer = http.HTTPStatus.OK, wire.dumps(noise_report(t_s, arrays, source=name)).encode()
    except (RecordingError, NoiseReportError) as exc:
        answer = http.HTTPStatus.UNPROCESSABLE_ENTITY, f"{name}: {exc}\n".encode()
    _kept[key] = answer
    while len(_kept) > KEPT_REPORTS:
        _kept.popitem(last=False)
    return answer


async def noise_response(control, name: str | None, respond):
    """`respond(status, content_type, body)` builds the Response (the /recordings module's)."""
    if name is None:
        return respond(http.HTTPStatus.BAD_REQUEST, "text/plain; charset=utf-8", b"not a recording name\n")
    from .recordings_http import all_running
    if name in all_running(control.gateway):
        return respond(http.HTTPStatus.CONFLICT, "text/plain; charset=utf-8",
                       f"{name} is still being recorded: stop it first\n".encode())
    jobs = getattr(control, "noise_jobs", None)
    if jobs is None:
        jobs = control.noise_jobs = {}  # name -> the task computing its report
        control.noise_lock = asyncio.Lock()

    async def compute() -> tuple[int, bytes]:
        async with control.noise_lock:  # one report at a time for this stream
            try:
                return await asyncio.to_thread(_report_bytes, control.directory, name)
            except OSError as exc:
                return http.HTTPStatus.INTERNAL_SERVER_ERROR, f"{name}: {exc.strerror or exc}\n".encode()

    task = jobs.get(name)
    if task is None or (task.done() and not _is_current(control.directory, name, task)):
        task = jobs[name] = asyncio.get_running_loop().create_task(compute(), name=f"noise report {name}")
        task.key = await asyncio.to_thread(_file_key, control.directory, name)
    try:
        status, body = await asyncio.wait_for(asyncio.shield(task), WAIT_S)
    except TimeoutError:
        response = respond(http.HTTPStatus.ACCEPTED, "application/json", b'{"state":"computing"}')
        response.headers["Retry-After"] = "1"
        return response
    kind = "application/json" if status == http.HTTPStatus.OK else "text/plain; charset=utf-8"
    return respond(status, kind, body)


def _is_current(directory, name: str, task) -> bool:
    """The finished task's answer is for the file as it is now."""
    try:
        return getattr(task, "key", None) == _file_key(directory, name)
    except OSError:
        return False
