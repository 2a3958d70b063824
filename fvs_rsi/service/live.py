"""The Foxglove WebSocket view (``fvs-rsi serve --live``): Foxglove or Lichtblick connect to
ws://live_host:live_port and see the same channels as the recording. The SDK's server speaks the
Foxglove WebSocket protocol under its current name, subprotocol ``foxglove.sdk.v1`` (the same
protocol as ``foxglove.websocket.v1``; a viewer that offers only the old name is refused).
The server runs on its own threads (Rust, no GIL held while sending); the service only logs
into the shared context from its telemetry pump."""

from __future__ import annotations

import foxglove
from foxglove.websocket import WebSocketServer

__all__ = ["start_live_view"]

# A viewer that stops reading loses its oldest messages past this many, rather than the
# service buffering without bound (2 s of the pose channels at 50 Hz).
_BACKLOG_MESSAGES = 512


def start_live_view(host: str, port: int, context: foxglove.Context) -> WebSocketServer:
    """OSError, one line, if the port cannot be had (in use, not permitted)."""
    try:
        return foxglove.start_server(
            name="fvs-rsi",
            host=host,
            port=port,
            context=context,
            message_backlog_size=_BACKLOG_MESSAGES,
        )
    except RuntimeError as exc:
        reason = str(exc).removeprefix("FoxgloveError: ")
        raise OSError(f"cannot serve the live view on {host}:{port}: {reason}") from None
