"""The one exception the protocol layer raises for a bad datagram.

Every way a datagram can be wrong (too large, a DTD, malformed XML, a missing or non-numeric
value, the wrong root) ends here, with a short ``reason`` the service can count by and, when the
IPOC could still be read, the IPOC itself: the service then answers that IPOC with a zero
correction so the robot's late counter does not climb while the packet is refused.
"""

from __future__ import annotations

from fvs_rsi.errors import FvsRsiError


class ProtocolError(FvsRsiError, ValueError):
    """A datagram that is not a well-formed RSI packet.

    reason: short and fixed per kind of problem ("DTD refused", "datagram too large", ...), so
        counters can be keyed on it; detail: the specific element, value or parser message.
    ipoc: the IPOC text of the bad packet when it could be read unambiguously, else None.
    candidates: every IPOC-looking value in an ambiguous packet (two IPOCs, one in a comment,
        CDATA or a nested element), for the service to find the robot's own among; else ().
    """

    __slots__ = ("candidates", "detail", "ipoc", "reason")

    def __init__(
        self,
        reason: str,
        detail: str | None = None,
        ipoc: str | None = None,
        candidates: tuple[str, ...] = (),
    ) -> None:
        self.reason = reason
        self.detail = detail
        self.ipoc = ipoc
        self.candidates = candidates
        super().__init__(reason if detail is None else f"{reason}: {detail}")
