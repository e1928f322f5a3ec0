"""Headers the gateway decides by must come once: a request with two Host, Origin or
X-Forwarded-For headers is refused with 400 before anything reads them.

Which of two values counts is anyone's guess (a proxy in front and the gateway could each take
another: one checks the first Host, the other answers the second), and websockets' `Headers.get`
raises MultipleValuesError on them (it was a 500 and a traceback per request, before any
authentication: a log flood). Refusals closer together than EPISODE_S are one episode: one log line
when it starts, the count in the next episode's line.
"""

from __future__ import annotations

import http
import sys
import time

from websockets.datastructures import Headers
from websockets.http11 import Request, Response

SINGLE = ("Host", "Origin", "X-Forwarded-For")
EPISODE_S = 10.0


class SingleHeaders:
    """The check, with its log episodes (one per server)."""

    def __init__(self, stream=None) -> None:
        self.stream = stream  # where the line goes (None: stderr at the time)
        self.refused = 0
        self._last: float | None = None  # the last refusal's time
        self._episode_start = 0  # `refused` when the current episode began

    def refusal(self, request: Request, peer: str | None = None) -> Response | None:
        """400 for a request that repeats one of SINGLE, else None."""
        repeated = next((name for name in SINGLE if len(request.headers.get_all(name)) > 1), None)
        if repeated is None:
            return None
        self.refused += 1
        now = time.monotonic()
        if self._last is None or now - self._last > EPISODE_S:
            before = self.refused - 1 - self._episode_start
            earlier = f"; {before} more in the previous episode" if before > 0 else ""
            print(f"imuscope: warning: refused a request with a repeated {repeated} header from "
                  f"{peer or 'an unknown peer'} (400); more within {EPISODE_S:g} s are counted, not logged{earlier}",
                  file=self.stream or sys.stderr, flush=True)
            self._episode_start = self.refused - 1
        self._last = now
        body = f"a request may carry one {repeated} header, not several\n".encode()
        headers = Headers([("Content-Type", "text/plain; charset=utf-8"), ("Content-Length", str(len(body))),
                           ("Cache-Control", "no-cache"), ("X-Content-Type-Options", "nosniff"),
                           ("Connection", "close")])
        return Response(http.HTTPStatus.BAD_REQUEST.value, http.HTTPStatus.BAD_REQUEST.phrase, headers, body)


__all__ = ["SINGLE", "SingleHeaders"]
