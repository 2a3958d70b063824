"""What one answered packet changed, as the core tells it to whoever drives it.

``ServiceCore.on_datagram`` returns a ``Reply`` whose ``event`` says what kind of answer went out
and what happened with it, so a caller (the runner's summary, the scan, a test, an embedding
program) reacts to these facts instead of reaching into the core's fusion, session or
supervisor, or guessing from counters that moved.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from fvs_rsi.control.supervisor import State
from fvs_rsi.rot3 import Pose, transform_rows


class EventKind(enum.Enum):
    CYCLE = "cycle"  # a new robot cycle, answered with the supervised correction
    ZERO = "zero"  # answered with zero: a duplicate, stale, malformed or RIst-less packet


# A NamedTuple, not a frozen dataclass: as immutable, and built in a quarter of the time (one
# or more a packet, issue 14).
class CycleEvent(NamedTuple):
    kind: EventKind
    error_norm: float | None  # |e| of this cycle's servo step (m-and-rad norm); None: no step
    state: State  # the supervisor's state after this answer
    reason: str | None  # why the supervisor is not tracking (None while it is)
    session_started: bool  # this packet opened a new RSI session (the first one, or after a gap)
    robot_missed: bool  # the robot missed answers before it (its Delay rose, or cycles skipped)
    stop: bool  # this answer carries Stop = 1


@dataclass(frozen=True, slots=True)
class CycleRecord:
    """One row of telemetry (see --record)."""

    t_s: float
    ipoc: str
    rist: tuple[float, float, float, float, float, float]
    error: tuple[float, ...]
    korr: tuple[float, float, float, float, float, float]
    vision_age_s: float | None
    state: str
    t_cam_hole: np.ndarray | None = None  # 4x4, m: the fused hole pose this cycle servoed on


class RecordSink(Protocol):
    """Where the core puts one CycleRecord per new cycle (a bounded deque, typically)."""

    def append(self, record: CycleRecord, /) -> None: ...


# A NamedTuple, not a frozen dataclass: as immutable, and built in a quarter of the time (one
# or more a packet, issue 14).
class Reply(NamedTuple):
    payload: bytes
    tcp: Pose | None  # the TCP pose steered from (RIst, or the last plausible one), floats, m
    event: CycleEvent

    @property
    def t_base_tcp(self) -> np.ndarray | None:
        """``tcp`` as a 4x4 (metres), for the camera; built on demand, not per packet."""
        return None if self.tcp is None else np.array(transform_rows(*self.tcp))
