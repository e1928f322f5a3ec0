"""The gateway's one way to build an HTTP answer (the dashboard's files, /healthz, refusals, /recordings).

Every answer carries its Content-Type and Content-Length, `X-Content-Type-Options: nosniff` and a
Cache-Control: NO_CACHE by default (a cache may keep it but must ask again before each use: the
dashboard's files, /healthz, refusals), NO_STORE for the operator's recordings and their listing
(nothing of them is written to a browser's or proxy's cache).
"""

from __future__ import annotations

import http

from websockets.datastructures import Headers
from websockets.http11 import Response

TEXT = "text/plain; charset=utf-8"
NO_CACHE = "no-cache"
NO_STORE = "no-store"


def make_response(status: http.HTTPStatus, content_type: str, body: bytes, allow: str | None = None,
             cache: str = NO_CACHE) -> Response:
    """`body` as `content_type`; `allow`: the Allow header (a 405's methods)."""
    headers = Headers([("Content-Type", content_type), ("Content-Length", str(len(body))),
                       ("Cache-Control", cache), ("X-Content-Type-Options", "nosniff")])
    if allow is not None:
        headers["Allow"] = allow
    return Response(status.value, status.phrase, headers, body)


def text_response(status: http.HTTPStatus, text: str, cache: str = NO_CACHE) -> Response:
    """`text` as UTF-8 plain text."""
    return make_response(status, TEXT, text.encode(), cache=cache)
