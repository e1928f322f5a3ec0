"""The operator's `/recordings` HTTP routes.

- `/recordings` (operator only: 401 without a valid token, 403 for a viewer token when shared):
  GET the list, GET / HEAD `/recordings/NAME` a download (one byte range allowed), DELETE
  `/recordings/NAME`; GET `/recordings/NAME/noise` its noise report (recordings_noise.py), GET
  `/recordings/NAME/markers` its markers as a markers file (markers.py, to download). The file
  work runs in a thread: the stream goes on meanwhile.
"""

from __future__ import annotations

import asyncio
import http
import os
from typing import Any
from urllib.parse import unquote

from websockets.datastructures import Headers
from websockets.http11 import Request, Response

from ..serve import wire
from ..serve.access import OPERATOR
from ..serve.http_response import NO_STORE, make_response, text_response
from ..serve.http_routes import byte_range, shown
from .recordings_control import RecordingsControl
from .markers import markers_document, sidecar_path
from .recordings_dir import RECORDING_NAME, RecordingsDir

CONTENT_TYPES = {".csv": "text/csv; charset=us-ascii", ".mcap": "application/octet-stream"}
# One response is built whole in memory and written by the event loop: 60 MiB held the stream for
# ~0.12 s, 298 MiB for ~1.2 s (measured). A larger file goes in byte ranges (curl -r) of this much.
MAX_DOWNLOAD_BYTES = 64 << 20
ROUTE = "/recordings"
MARKERS_SUFFIX = "/markers"


def is_recordings_path(path: str) -> bool:
    return path == ROUTE or path.startswith(ROUTE + "/")


async def recordings_response(access, stream, request: Request) -> Response:
    """The answer to a request for /recordings or /recordings/NAME (any method) on `stream` under
    the port's AccessPolicy `access`; never raises."""
    refusal = _refusal(access, request)
    if refusal is not None:
        return refusal
    control = stream.feature("recordings")
    if control is None:
        return _text(http.HTTPStatus.NOT_FOUND, "this gateway keeps no recordings\n")
    path = request.path.split("?", 1)[0]
    if path in (ROUTE, ROUTE + "/"):
        return await _list_response(control, request.method)
    from .recordings_noise import is_noise_path, noise_response
    if is_noise_path(path) and request.method == "GET":  # GET /recordings/NAME/noise: the noise report
        return await noise_response(control, _name_in(path.removesuffix("/noise")), _response)
    if path.endswith(MARKERS_SUFFIX) and request.method == "GET":  # GET /recordings/NAME/markers
        return await asyncio.to_thread(_markers, control.directory, _name_in(path.removesuffix(MARKERS_SUFFIX)))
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


def _refusal(access, request: Request) -> Response | None:
    """401 without a valid token (shared), 403 for a viewer or a foreign page's Origin."""
    role = access.role_of(request.path)
    if role is None:
        return _text(http.HTTPStatus.UNAUTHORIZED, "the recordings are the operator's: open the operator link\n")
    if role != OPERATOR:
        return _text(http.HTTPStatus.FORBIDDEN, "the recordings are the operator's; this is a viewer link\n")
    if not access.origin_allowed(request.headers.get("Origin"), request.headers.get("Host")):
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
        control = stream.feature("recordings")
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


def _markers(directory: RecordingsDir, name: str | None) -> Response:
    """A recording's markers (its sidecar, or its MCAP's channel) as a markers file, to download."""
    path = directory.find(name) if name is not None else None
    if path is None:
        return _text(http.HTTPStatus.NOT_FOUND, f"no recording named {shown(str(name))}\n")
    response = _response(http.HTTPStatus.OK, "application/json", wire.dumps(markers_document(path)).encode())
    response.headers["Content-Disposition"] = f'attachment; filename="{sidecar_path(path).name}"'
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


def _text(status: http.HTTPStatus, text: str) -> Response:
    return text_response(status, text, cache=NO_STORE)


def _response(status: http.HTTPStatus, content_type: str, body: bytes) -> Response:
    return make_response(status, content_type, body, cache=NO_STORE)  # recordings are kept in no cache

