"""The tip's travel along the hole axis during the insertion task: a trapezoidal profile.

``s`` (metres) is how far the tip has been commanded past the aligned standoff pose, along the
hole axis; ``v`` (m/s) its rate. Each cycle ``advance`` moves s towards a goal (standoff + depth
to insert, 0 to retract) at up to ``speed`` with an acceleration of at most ``accel``, braking
so that it arrives at rest (v² ≤ 2·accel·distance left). ``go`` False (a doubtful cycle: the
supervisor is ramping the step down) brakes it to rest at the same acceleration, so the goal
never runs ahead of a robot that stopped.

The step ds = v·τ is the feedforward of the insertion; the visual servo, driven towards the hole
pose shifted by s, corrects what the robot did not follow. Pure: τ is fixed, no clock.
"""

from __future__ import annotations

import math


class AxisPath:
    __slots__ = ("_accel", "_cycle_s", "_speed", "s", "v")

    def __init__(self, speed_m_s: float, accel_m_s2: float, cycle_s: float) -> None:
        if not (speed_m_s > 0.0 and accel_m_s2 > 0.0 and cycle_s > 0.0):
            raise ValueError("speed, acceleration and cycle must be > 0")
        self._speed = speed_m_s
        self._accel = accel_m_s2
        self._cycle_s = cycle_s
        self.s = 0.0
        self.v = 0.0

    @property
    def braking_m(self) -> float:
        """The distance a move at full speed needs to come to rest."""
        return self._speed * self._speed / (2.0 * self._accel)

    def at(self, goal_m: float) -> bool:
        """At the goal and at rest there."""
        return self.s == goal_m and self.v == 0.0

    def advance(self, goal_m: float, go: bool) -> float:
        """One cycle towards ``goal_m`` (``go`` False: brake to rest); returns ds (metres)."""
        tau = self._cycle_s
        dv = self._accel * tau
        left = goal_m - self.s
        if go and left != 0.0:
            # The speed from which braking at accel still stops at the goal, one cycle early
            # (the discrete step travels v·τ before the next brake).
            reachable = math.sqrt(2.0 * self._accel * abs(left)) - dv
            wanted = math.copysign(min(self._speed, max(reachable, dv)), left)
        else:
            wanted = 0.0
        self.v = min(max(wanted, self.v - dv), self.v + dv)
        ds = self.v * tau
        if go and left != 0.0 and abs(ds) >= abs(left) and ds * left > 0.0:
            ds, self.v = left, 0.0  # arrives this cycle (within one dv of rest)
        self.s += ds
        return ds
