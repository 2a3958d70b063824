"""Is the RSI address on an interface of this PC, and is the port free?

Both by binding a UDP socket, which sends nothing: EADDRNOTAVAIL means no interface has the
address, EADDRINUSE that something (another serve?) holds the port.
"""

from __future__ import annotations

import errno
import fcntl
import ipaddress
import socket
import struct

from fvs_rsi.config import RsiConfig
from fvs_rsi.doctor.result import Check

_SIOCGIFADDR = 0x8915  # Linux ioctl: an interface's IPv4 address


def interface_of(address: str) -> str | None:
    """The name of the interface holding an IPv4 ``address`` (None if none does)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        for _, name in socket.if_nameindex():
            try:
                raw = fcntl.ioctl(sock.fileno(), _SIOCGIFADDR, struct.pack("256s", name.encode()))
            except OSError:
                continue
            if socket.inet_ntoa(raw[20:24]) == address:
                return name
    return None


def _bind_error(host: str, port: int) -> OSError | None:
    """Why a UDP socket cannot bind (host, port), or None; the socket is closed at once."""
    family = socket.AF_INET6 if ipaddress.ip_address(host).version == 6 else socket.AF_INET
    with socket.socket(family, socket.SOCK_DGRAM) as sock:
        try:
            sock.bind((host, port))
        except OSError as exc:
            return exc
    return None


def check_address(rsi: RsiConfig) -> Check:
    ip = ipaddress.ip_address(rsi.host)
    if ip.is_unspecified:
        return Check(
            "rsi address",
            "warn",
            f"[rsi] host {rsi.host}: every interface, the office network too",
            "set [rsi] host to this PC's address on the RSI link (IP_NUMBER of the robot's file)",
        )
    exc = _bind_error(rsi.host, 0)
    if exc is not None:
        if exc.errno == errno.EADDRNOTAVAIL:
            return Check(
                "rsi address",
                "fail",
                f"{rsi.host} is on no interface of this PC",
                "configure the RSI interface with this address, or fix [rsi] host",
            )
        return Check("rsi address", "fail", f"{rsi.host}: {exc.strerror}", "fix [rsi] host")
    name = interface_of(rsi.host) if ip.version == 4 else None
    where = f" on {name}" if name else ""
    return Check("rsi address", "ok", f"{rsi.host}{where}")


def check_port(rsi: RsiConfig) -> Check:
    if rsi.port == 0:
        return Check(
            "rsi port",
            "warn",
            "[rsi] port 0: a free port is picked at start",
            "the robot sends to a fixed PORT: set [rsi] port (49152 is usual)",
        )
    exc = _bind_error(rsi.host, rsi.port)
    if exc is not None:
        if exc.errno == errno.EADDRINUSE:
            return Check(
                "rsi port",
                "fail",
                f"UDP {rsi.host}:{rsi.port} is taken",
                "stop what holds it (another fvs-rsi serve?) or change [rsi] port and PORT",
            )
        return Check("rsi port", "fail", f"{rsi.host}:{rsi.port}: {exc.strerror}", "fix [rsi]")
    return Check("rsi port", "ok", f"UDP {rsi.host}:{rsi.port} is free")
