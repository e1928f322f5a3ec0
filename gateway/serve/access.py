"""Who may connect, and as what: the operator (controls the gateway) or a viewer (reads only).

- Without `--share` every connection is the operator (the person at the desk), as before: the
  gateway listens on loopback only unless told otherwise with `--host` (it then warns).
- With `--share` it listens beyond loopback. Every connection then needs a token in its URL
  (`?token=...`): the viewer token gives the viewer role, the operator token the operator role.
  No role ever comes from the peer's address: behind a same-host reverse proxy or a tunnel every
  visitor would look local. The desk user opens the operator link that the console prints.
  Anything else gets no data: the WebSocket handshake is refused with 401.
- The Host header must name this gateway (DNS rebinding: a hostile page whose name resolves to
  127.0.0.1 would otherwise pass the Origin check below): IP addresses, loopback names, this
  machine's names, the hosts of `--allow-origin` and those given with `--allow-host`.
- Tokens come from `secrets` (128 bits), are compared in constant time (`hmac.compare_digest`),
  and are never logged; the viewer token can be rotated while running (viewers holding the old one
  are disconnected).
- Browsers send an Origin header: it must be the gateway's own origin (scheme://host:port the
  browser used to reach it) or one given with `--allow-origin`; a foreign or look-alike Origin gets
  403 (cross-site WebSocket hijacking). Clients that send no Origin (scripts) still need a token.
"""

from __future__ import annotations

import functools
import hmac
import ipaddress
import secrets
import socket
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


def _is_ip_address(name: str) -> bool:
    try:
        ipaddress.ip_address(name.split("%", 1)[0])
        return True
    except ValueError:
        return False


def host_name_of(host: str | None) -> str | None:
    """The name in a Host header (`name`, `name:port`, `[v6]:port`), lower case; None if malformed."""
    if not host or len(host) > 255:
        return None
    host = host.strip().lower()
    if host.startswith("["):
        name, sep, rest = host[1:].partition("]")
        if not sep or (rest and not (rest.startswith(":") and rest[1:].isdigit())):
            return None
        return name if _is_ip_address(name) else None
    name, _, port = host.partition(":")
    if port and not port.isdigit():
        return None
    name = name.rstrip(".")
    if not name or not all(c.isalnum() or c in "-._" for c in name):
        return None
    return name


@functools.cache
def machine_host_names() -> tuple[str, ...]:
    """The names this machine goes by (what the console prints in shared links)."""
    names = {socket.gethostname()}
    try:
        names.add(socket.getfqdn())
    except OSError:
        pass
    return tuple(n.lower() for n in names if n)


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
    allowed_hosts: tuple[str, ...] = ()  # added with --allow-host ("*": any, behind a proxy that checks)

    def role_of(self, path: str) -> str | None:
        """The role of a request for `path` (by its `?token=`), or None (refuse): every route asks this."""
        return self.role(token_of(path))

    def role(self, token: str | None) -> str | None:
        """The role a connection gets, or None (refuse)."""
        if not self.share:
            return OPERATOR  # not shared: whoever can reach the (loopback) port is at the desk
        if token is None:
            return None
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

    def host_allowed(self, host: str | None) -> bool:
        """Whether a request's Host header names this gateway (see the module's docstring)."""
        name = host_name_of(host)
        if name is None:
            return False
        if "*" in self.allowed_hosts or _is_ip_address(name):
            return True
        if name == "localhost" or name.endswith(".localhost"):
            return True
        known = {*machine_host_names(), *self.allowed_hosts,
                 *(host_name_of(urlsplit(origin).netloc) for origin in self.allowed_origins)}
        return name in {n.lower() for n in known if n}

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
