"""What the scan knows of the robot, built from the core's cycle events as the answers go out.

The scan runs in the service's event loop; ``RobotWatch.on_reply`` is subscribed to the Service
(called once per answer, on the packet path: a few comparisons and a deque append). It keeps
the RIst history the scan moves its observations into BASE with, notes the first cycle, the
moment the servo has settled on the current target, and the first robot-side problem (a new
RSI session, the supervisor stopping the robot); each of these sets ``wake``, which the scan
awaits instead of polling the core.
"""

from __future__ import annotations

import asyncio

import numpy as np

from fvs_rsi.control.fusion import PoseHistory
from fvs_rsi.control.supervisor import State
from fvs_rsi.service.events import EventKind, Reply

# New-target cycles whose |e| is not yet of the new target (the one being answered when it was
# set, and the next, whose step the servo computed against it first).
_TARGET_SETTLING_CYCLES = 2


class RobotWatch:
    def __init__(self, settle_hold_s: float) -> None:
        self.settle_hold_s = settle_hold_s  # |e| below the threshold this long: arrived
        self.history = PoseHistory()
        self.wake = asyncio.Event()
        self.cycles = 0  # new cycles answered since the watch was subscribed
        self.last_packet_s: float | None = None
        self.error_norm: float | None = None  # of the last cycle with a servo step
        self.state: State | None = None
        self.problem: str | None = None  # the first robot-side reason the scan cannot go on
        self.arrived_s: float | None = None  # when the servo settled on the current target
        self._settle_m: float | None = None
        self._skip = 0
        self._settled_since: float | None = None

    def expect_arrival(self, settle_m: float) -> None:
        """A new target was just set: watch for |e| ≤ ``settle_m`` held for ``settle_hold_s``."""
        self._settle_m = settle_m
        self._skip = _TARGET_SETTLING_CYCLES
        self._settled_since = None
        self.arrived_s = None

    def on_reply(self, now_s: float, reply: Reply) -> None:
        event = reply.event
        self.last_packet_s = now_s
        self.state = event.state
        if event.session_started and self.cycles > 0 and self.problem is None:
            self.problem = "the robot started a new RSI session during the scan"
            self.wake.set()
        if event.state in (State.STOPPING, State.STOPPED) and self.problem is None:
            self.problem = f"the service stopped the robot: {event.reason}"
            self.wake.set()
        if event.kind is not EventKind.CYCLE:
            return
        if reply.t_base_tcp is not None:
            self.history.add(now_s, reply.t_base_tcp)
        self.cycles += 1
        if self.cycles == 1:
            self.wake.set()
        if event.error_norm is not None:
            self.error_norm = event.error_norm
        self._note_settling(now_s, event.error_norm, event.state)

    def tcp_at(self, time_s: float, tolerance_s: float) -> np.ndarray | None:
        return self.history.at(time_s, tolerance_s)

    def _note_settling(self, now_s: float, error_norm: float | None, state: State) -> None:
        settle_m = self._settle_m
        if settle_m is None or self.arrived_s is not None:
            return
        if self._skip > 0:
            self._skip -= 1
            return
        if state is State.TRACKING and error_norm is not None and error_norm <= settle_m:
            if self._settled_since is None:
                self._settled_since = now_s
            if now_s - self._settled_since >= self.settle_hold_s:
                self.arrived_s = now_s
                self.wake.set()
        else:
            self._settled_since = None
