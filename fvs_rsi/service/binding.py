"""One robot per RSI session: which datagram sources may talk to the servo (pure, no clock).

``[rsi] allowed_robots`` lists ``ip`` (any port of that address) or ``ip:port`` (``[v6]:port``
for IPv6); empty allows any source. Allowed is not enough: the first allowed *source* (address
and port) whose packet opens an RSI session (a well-formed <Rob>: junk opens none) owns the
session until it sends none for the session gap (the core's SESSION_GAP_S: RSI_OFF, a
robot-side stop, a restart). Meanwhile every datagram from any
other source is dropped before the core sees it, so a second robot, a second process on the
robot's address or a spoofer on another port is never answered and never touches the pose
history, the servo, the supervisor or the POSCORR mirror. A robot that restarts RSI from a new
port after the gap simply becomes the next owner.
"""

from __future__ import annotations

import ipaddress
from collections.abc import Iterable
from functools import lru_cache

from fvs_rsi.robot_address import parse_robot

Source = tuple[str, int]

WARN_PERIOD_S = 1.0  # a dropped-packet warning at most this often


class RobotBinding:
    """Admit or drop each datagram by its source; counts both kinds of drop."""

    __slots__ = (
        "_addresses",
        "_gap_s",
        "_last_warn_s",
        "_owner_last_s",
        "_sources",
        "dropped_not_allowed",
        "dropped_not_owner",
        "owner",
    )

    def __init__(self, allowed: Iterable[str], session_gap_s: float) -> None:
        self._addresses: set[str] = set()
        self._sources: set[Source] = set()
        for entry in allowed:
            ip, port = parse_robot(entry)
            if port is None:
                self._addresses.add(ip)
            else:
                self._sources.add((ip, port))
        self._gap_s = session_gap_s
        self.owner: Source | None = None
        self._owner_last_s = 0.0
        self._last_warn_s: float | None = None
        self.dropped_not_allowed = 0
        self.dropped_not_owner = 0

    def allowed(self, source: Source) -> bool:
        if not (self._addresses or self._sources):
            return True
        ip = _normalised(source[0])
        return ip in self._addresses or (ip, source[1]) in self._sources

    def admit(self, source: Source, now_s: float) -> bool:
        """True: the packet goes to the core. ``now_s``: its receive time (s)."""
        if not self.allowed(source):
            self.dropped_not_allowed += 1
            return False
        if self.owner is None or now_s - self._owner_last_s > self._gap_s:
            return True  # no session: any allowed source may open one
        if (_normalised(source[0]), source[1]) != self.owner:
            self.dropped_not_owner += 1
            return False
        return True

    def claim(self, source: Source, now_s: float) -> None:
        """The core took this source's packet as the robot's (it opened or kept a session)."""
        self.owner = (_normalised(source[0]), source[1])
        self._owner_last_s = now_s

    def warning_due(self, now_s: float) -> bool:
        """Whether to log a drop now (at most once every WARN_PERIOD_S)."""
        if self._last_warn_s is not None and now_s - self._last_warn_s < WARN_PERIOD_S:
            return False
        self._last_warn_s = now_s
        return True


@lru_cache(maxsize=256)
def _normalised(ip: str) -> str:
    """The canonical text of ``ip`` (zone cut off). Cached: it runs up to three times a packet,
    and ipaddress's parser made admit + claim cost 7.6 µs hot, 42 µs after a 4 ms sleep (0.4 /
    7.2 µs cached; benchmarks/bench_binding.py); a flood from many sources only churns the
    bounded cache."""
    try:
        return str(ipaddress.ip_address(ip.split("%", 1)[0]))
    except ValueError:
        return ip
