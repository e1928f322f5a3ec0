"""This machine's addresses that other machines may reach (for the --share links): every non-loopback
IPv4 address of its interfaces and every global-scope IPv6 address, without extra packages.

Linux: IPv4 from the SIOCGIFADDR ioctl per interface, IPv6 from /proc/net/if_inet6. Elsewhere (or
when those fail) the address the default route would use, found with an unconnected UDP socket's
connect() (which sends nothing)."""

from __future__ import annotations

import ipaddress
import socket
import struct

SIOCGIFADDR = 0x8915  # linux/sockios.h
_IF_INET6 = "/proc/net/if_inet6"
_PROBE = {socket.AF_INET: ("192.0.2.1", 9), socket.AF_INET6: ("2001:db8::1", 9)}  # documentation ranges


def _ipv4_of_interfaces() -> list[str]:
    try:
        import fcntl
    except ImportError:
        return []
    found = []
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for _, name in socket.if_nameindex():
            request = struct.pack("256s", name.encode()[:15])
            try:
                answer = fcntl.ioctl(s.fileno(), SIOCGIFADDR, request)
            except OSError:  # no IPv4 address on it, or down
                continue
            found.append(socket.inet_ntoa(answer[20:24]))
    return found


def _ipv6_of_interfaces() -> list[str]:
    try:
        with open(_IF_INET6, encoding="ascii") as f:
            lines = f.read().splitlines()
    except OSError:
        return []
    found = []
    for line in lines:
        parts = line.split()
        if len(parts) >= 4 and parts[3] == "00":  # scope global (not host 10, not link 20)
            found.append(str(ipaddress.IPv6Address(bytes.fromhex(parts[0]))))
    return found


def _default_route_address(family: int) -> list[str]:
    try:
        with socket.socket(family, socket.SOCK_DGRAM) as s:
            s.connect(_PROBE[family])
            return [s.getsockname()[0]]
    except OSError:
        return []


def reachable_addresses(ipv6: bool = True) -> list[str]:
    """Non-loopback, non-link-local addresses of this machine, IPv4 first, each once."""
    candidates = _ipv4_of_interfaces() or _default_route_address(socket.AF_INET)
    if ipv6:
        candidates += _ipv6_of_interfaces() or _default_route_address(socket.AF_INET6)
    seen: list[str] = []
    for text in candidates:
        address = ipaddress.ip_address(text)
        if address.is_loopback or address.is_link_local or address.is_unspecified or text in seen:
            continue
        seen.append(text)
    return seen


def url_host(address: str) -> str:
    """An address as it goes into a URL (IPv6 in brackets)."""
    return f"[{address}]" if ":" in address else address


def link_hosts(bind_host: str) -> list[str]:
    """The hosts to put into links for others, as they go into a URL: for a wildcard bind (0.0.0.0, or
    :: with IPv6) each reachable address, then this machine's name (which other machines may not
    resolve); for any other bind address just that one."""
    if bind_host not in ("0.0.0.0", "::", ""):
        return [url_host(bind_host)]
    return [url_host(a) for a in reachable_addresses(ipv6=bind_host != "0.0.0.0")] + [socket.gethostname()]
