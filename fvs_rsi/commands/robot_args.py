"""The flags every command that moves a robot over RSI shares (scan --through-rsi, calibrate)."""

from __future__ import annotations

import argparse
import asyncio
import math
from collections.abc import Coroutine
from typing import Any, TypeVar

import uvloop

from fvs_rsi.commands import CommandError
from fvs_rsi.scan.grid import GridError

__all__ = ["add_robot_arguments", "check_robot_arguments", "serve_robot_task"]

T = TypeVar("T")


def add_robot_arguments(parser: argparse.ArgumentParser, applies_to: str = "") -> None:
    """``--robot-external`` and ``--connect-timeout``; ``applies_to`` prefixes their help
    (e.g. "--through-rsi: ") where they only count with another flag."""
    parser.add_argument(
        "--robot-external",
        action="store_true",
        help=f"{applies_to}serve [rsi] host:port for a real robot instead of the bundled emulator",
    )
    parser.add_argument(
        "--connect-timeout",
        type=float,
        default=60.0,
        help=f"{applies_to}how long to wait for the robot's first packet, s",
    )


def check_robot_arguments(args: argparse.Namespace) -> None:
    """CommandError for a wait that is not a positive, finite time (nan and inf parse as floats)."""
    if not (math.isfinite(args.connect_timeout) and args.connect_timeout > 0.0):
        raise CommandError("--connect-timeout must be > 0")


def serve_robot_task(task: Coroutine[Any, Any, T]) -> T:
    """Run a task that serves [rsi] (on uvloop) to its end; one-line CommandErrors for a port
    that cannot be served and for a start pose refused before anything moved."""
    try:
        with asyncio.Runner(loop_factory=uvloop.new_event_loop) as runner:
            return runner.run(task)
    except OSError as exc:  # e.g. the port is taken: one line from the service
        raise CommandError(str(exc)) from None
    except GridError as exc:  # refused at the start pose, before anything moved
        raise CommandError(str(exc)) from None
