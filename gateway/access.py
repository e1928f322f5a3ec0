"""Who may connect, and as what: the operator (controls the gateway) or a viewer (reads only).

- Without `--share` every connection is the operator (the person at the desk), as before: the
  gateway listens on loopback only unless told otherwise with `--host` (it then warns).
- With `--share` it listens beyond loopback. A connection then needs a token in its URL
  (`?token=...`): the viewer token gives the viewer role, the operator token the operator role; a
  loopback connection without a token is still the operator. Anything else gets no data: the
  WebSocket handshake is refused with 401.
- Tokens come from `secrets` (128 bits), are compared in constant time (`hmac.compare_digest`),
  and are never logged; the viewer token can be rotated while running (viewers holding the old one
  are disconnected).
- Browsers send an Origin header: it must be the gateway's own origin (scheme://host:port the
  browser used to reach it) or one given with `--allow-origin`; a foreign or look-alike Origin gets
  403 (cross-site WebSocket hijacking). Clients that send no Origin (scripts) still need a token.
"""

from __future__ import annotations

import hmac
import ipaddress
import secrets
from dataclasses import dataclass, field
from urllib.parse import parse_qs, urlsplit

OPERATOR = "operator"
VIEWER = "viewer"


def new_token() -> str:
    return secrets.token_urlsafe(16)


def is_loopback(address: str | None) -> bool:
    if not address:
        return False
    try:
        return ipaddress.ip_address(address.split("%", 1)[0]).is_loopback
    except ValueError:
        return False


def token_of(path: str) -> str | None:
    """The `token` query parameter of a request path, if any."""
    values = parse_qs(urlsplit(path).query).get("token")
    return values[0] if values else None


@dataclass
class AccessPolicy:
    share: bool = False
    viewer_token: str = field(default_factory=new_token)
    operator_token: str = field(default_factory=new_token)
    allowed_origins: tuple[str, ...] = ()  # added with --allow-origin, e.g. "https://imu.example.org"
    loopback_is_operator: bool = True  # a token-less connection from this machine is the desk user

    def role(self, token: str | None, peer_address: str | None) -> str | None:
        """The role a connection gets, or None (refuse)."""
        if not self.share:
            return OPERATOR  # not shared: whoever can reach the (loopback) port is at the desk
        if token is None:
            return OPERATOR if self.loopback_is_operator and is_loopback(peer_address) else None
        if hmac.compare_digest(token.encode(), self.operator_token.encode()):
            return OPERATOR
        if hmac.compare_digest(token.encode(), self.viewer_token.encode()):
            return VIEWER
        return None

    def origin_allowed(self, origin: str | None, host: str | None) -> bool:
        """No Origin (not a browser): allowed here, the token decides. A browser's Origin must be
        exactly this gateway's own host (as the browser addressed it, http or https: behind a TLS
        proxy the page is https while the gateway speaks http) or one of the allowed origins."""
        if origin is None:
            return True
        own = {f"http://{host}", f"https://{host}"} if host else set()
        return origin in own or origin in self.allowed_origins

    def rotate_viewer_token(self) -> str:
        self.viewer_token = new_token()
        return self.viewer_token


class RateLimiter:
    """A token bucket: `rate_per_s` sustained, `burst` at once."""

    def __init__(self, rate_per_s: float = 5.0, burst: float = 10.0) -> None:
        self.rate, self.burst = rate_per_s, burst
        self.tokens = burst
        self.last: float | None = None
        self.refused = 0

    def allow(self, now: float) -> bool:
        if self.last is not None:
            self.tokens = min(self.burst, self.tokens + (now - self.last) * self.rate)
        self.last = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        self.refused += 1
        return False
