"""``[rsi] allowed_robots`` entries: ``ip`` (any port of that address) or ``ip:port``
(``[v6]:port`` for IPv6), parsed and written back in one normal form."""

from __future__ import annotations

import ipaddress

__all__ = ["format_robot", "parse_robot"]


def parse_robot(entry: str) -> tuple[str, int | None]:
    """``"ip"`` or ``"ip:port"`` / ``"[v6]:port"`` as (normalised ip, port or None).
    ValueError with a one-line reason otherwise."""
    text = entry.strip()
    try:
        return str(ipaddress.ip_address(text)), None
    except ValueError:
        pass
    if text.startswith("["):
        host, sep, port = text[1:].partition("]:")
    else:
        host, sep, port = text.rpartition(":")
    if not sep or not port.isascii() or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ValueError(f"{entry!r} is not an IP address or ip:port (port 1-65535)")
    if not text.startswith("[") and ":" in host:
        raise ValueError(f"{entry!r}: write an IPv6 address with a port as [addr]:port")
    return str(ipaddress.ip_address(host)), int(port)


def format_robot(ip: str, port: int | None) -> str:
    if port is None:
        return ip
    return f"[{ip}]:{port}" if ":" in ip else f"{ip}:{port}"
