"""The one base of every error fvs-rsi (and its bundled simulator) raises on purpose.

``except FvsRsiError`` catches a bad config, packet, file, grid, scan, setup or command line,
each already phrased as one readable line; anything else is a bug. Errors that are also a
``ValueError`` (a bad value handed in) stay one, so existing ``except ValueError`` still works.
"""

from __future__ import annotations

__all__ = ["FvsRsiError"]


class FvsRsiError(Exception):
    """Base of the project's exceptions; the message is one line for the user."""
