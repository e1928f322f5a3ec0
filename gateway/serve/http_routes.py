"""The dashboard's static files on the gateway's port: an allowlist, GET and HEAD, one byte range.

Only what the pages load is served: the folders and extensions in ALLOWLIST, listed once per web root
(`allowed_files`), looked up by exact URL, so no spelling of a path (`/./`, `..`, `%2e`) reaches
anything else. Answers: 200, 206 (one byte range), 400 (a control byte or bad percent-encoding in the
path), 404, 405 (with `Allow`), 414 (a path over MAX_PATH_CHARS), 416. HEAD gets GET's headers without
the body. Bodies name at most the first SHOWN_PATH_CHARS of a path; nothing here logs or raises.

websockets hands every request line to `process_request`, whatever its method (its own GET check runs
only for the WebSocket handshake), so the method is checked here. A request with a body never gets
here: websockets' parser closes such a connection without an answer.
"""

from __future__ import annotations

import functools
import http
import os
import re
from pathlib import Path
from urllib.parse import unquote

from websockets.datastructures import Headers
from websockets.http11 import Response

from .http_response import make_response, text_response

MAX_PATH_CHARS = 1024
SHOWN_PATH_CHARS = 60
ALLOWED_METHODS = ("GET", "HEAD")
# URL prefix -> folder under the web root, the extensions served from it, whether its subfolders count.
# The vendor folders are those web/index.html's import map points at (three, three/addons/, uplot, mqtt).
ALLOWLIST = (
    ("/", ".", (".html", ".css"), False),
    ("/src/", "src", (".js",), True),
    ("/vendor/three/build/", "node_modules/three/build", (".js",), False),
    ("/vendor/three/examples/jsm/", "node_modules/three/examples/jsm", (".js",), True),
    ("/vendor/uplot/dist/", "node_modules/uplot/dist", (".js", ".css"), False),
    ("/vendor/mqtt/dist/", "node_modules/mqtt/dist", (".js",), False),  # loaded only for ?mqtt=
)
INDEX = "/index.html"
CONTENT_TYPES = {".html": "text/html", ".css": "text/css", ".js": "text/javascript"}
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")
_BYTE_RANGE = re.compile(r"bytes=(\d{0,18})-(\d{0,18})", re.IGNORECASE)


def static_response(web_root: Path, method: str, path: str, headers: Headers) -> Response:
    """The answer to a plain HTTP request for `path` (without its query) under `web_root`."""
    response = _answer(web_root, method, path, headers)
    if method == "HEAD":
        response.body = b""  # the headers, Content-Length included, stay those of the GET
    return response


def _answer(web_root: Path, method: str, path: str, headers: Headers) -> Response:
    """static_response's answer, body included."""
    if len(path) > MAX_PATH_CHARS:
        return text_response(http.HTTPStatus.REQUEST_URI_TOO_LONG, f"the path is over {MAX_PATH_CHARS} characters\n")
    url = _decoded(path)
    if url is None:
        return text_response(http.HTTPStatus.BAD_REQUEST, "the path has a control character or bad percent-encoding\n")
    if method not in ALLOWED_METHODS:
        response = text_response(http.HTTPStatus.METHOD_NOT_ALLOWED, f"only {' and '.join(ALLOWED_METHODS)} here\n")
        response.headers["Allow"] = ", ".join(ALLOWED_METHODS)
        return response
    target = allowed_files(web_root).get(INDEX if url == "/" else url)
    content = _read(target)
    if content is None:
        return text_response(http.HTTPStatus.NOT_FOUND, f"not found: {shown(path)}\n")
    content_type = CONTENT_TYPES[target.suffix]
    if method == "GET":
        return _ranged(content_type, content, headers)
    return _file(http.HTTPStatus.OK, content_type, content)


def _read(target: Path | None) -> bytes | None:
    if target is None:
        return None
    try:
        return target.read_bytes()
    except OSError:  # removed or unreadable since the list was made
        return None


def shown(path: str) -> str:
    """A path as far as it may appear in a body or a log line: its first SHOWN_PATH_CHARS, printable."""
    cut = _CONTROL.sub("?", path[:SHOWN_PATH_CHARS])
    return cut + "..." if len(path) > SHOWN_PATH_CHARS else cut


def _decoded(path: str) -> str | None:
    """The percent-decoded path, or None if it has (or decodes to) a control character or bad UTF-8."""
    if _CONTROL.search(path):
        return None
    try:
        url = unquote(path, errors="strict")
    except UnicodeDecodeError:
        return None
    return None if _CONTROL.search(url) else url


@functools.lru_cache(maxsize=8)
def allowed_files(web_root: Path) -> dict[str, Path]:
    """URL -> file for every file ALLOWLIST admits under `web_root` (read once per web root)."""
    files: dict[str, Path] = {}
    root = web_root.resolve()
    for prefix, folder, extensions, recursive in ALLOWLIST:
        base = (root / folder).resolve()
        if not base.is_relative_to(root):
            continue
        for relative in _files_in(base, recursive):
            target = base / relative
            if target.suffix in extensions and target.resolve().is_relative_to(base):
                files[prefix + relative] = target
    return files


def _files_in(base: Path, recursive: bool) -> list[str]:
    """Regular files under `base`, as POSIX paths relative to it (symlinked folders are not entered)."""
    found = []
    for folder, subfolders, names in os.walk(base):
        if not recursive:
            subfolders.clear()
        relative = Path(folder).relative_to(base)
        found += [(relative / n).as_posix() for n in names if Path(folder, n).is_file()]
    return found


def _ranged(content_type: str, content: bytes, headers: Headers) -> Response:
    """200, or 206 / 416 for one byte range (RFC 9110 14.2); other range requests are ignored."""
    ranges = headers.get_all("Range")
    if len(ranges) != 1 or "If-Range" in headers:  # no validators are sent, so no If-Range can match
        return _file(http.HTTPStatus.OK, content_type, content)
    span = byte_range(ranges[0], len(content))
    if span is None:
        return _file(http.HTTPStatus.OK, content_type, content)
    if span == ():
        response = text_response(http.HTTPStatus.REQUESTED_RANGE_NOT_SATISFIABLE, "the range is outside the file\n")
        response.headers["Content-Range"] = f"bytes */{len(content)}"
        return response
    first, last = span
    response = _file(http.HTTPStatus.PARTIAL_CONTENT, content_type, content[first:last + 1])
    response.headers["Content-Range"] = f"bytes {first}-{last}/{len(content)}"
    return response


def byte_range(header: str, size: int) -> tuple[int, int] | tuple[()] | None:
    """One `bytes=first-last` range as (first, last) inclusive and clipped to `size`; () if no byte of
    it exists (unsatisfiable); None if the header is not one range this server supports (then ignored)."""
    match = _BYTE_RANGE.fullmatch(header.strip())
    if match is None or match.group(1) == match.group(2) == "":
        return None
    first, last = match.group(1), match.group(2)
    if first == "":  # a suffix: the last N bytes
        length = int(last)
        return (max(0, size - length), size - 1) if length > 0 and size > 0 else ()
    if last != "" and int(last) < int(first):
        return None  # invalid: ignored
    if int(first) >= size:
        return ()
    end = size - 1 if last == "" else min(int(last), size - 1)
    return int(first), end


def _file(status: http.HTTPStatus, content_type: str, body: bytes) -> Response:
    response = make_response(status, content_type, body)
    response.headers["Accept-Ranges"] = "bytes"
    return response
