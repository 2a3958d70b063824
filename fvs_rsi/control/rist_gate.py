"""Is the RIst of this packet a pose the robot can be in? A doubt, not a fact, when it is not.

The service steers from RIst (the pose history, the fused hole, the RKorr conversion), so a
corrupted or forged RIst (1e6 mm, ±1e308, a pose from another robot) would turn into a full
step in a new direction. Implausible, and then not used:

- outside the robot's reach: |p| > ``reach_m`` from the BASE origin;
- moved farther than the robot can since the last plausible pose: more than
  ``max_speed_m_s``·(elapsed + one cycle) in translation or ``max_speed_deg_s``·(elapsed + one
  cycle) in rotation (the extra cycle covers jitter in the receive times);
- not finite.

While doubted, the caller holds on the last plausible pose and ramps down. A robot that really
is elsewhere (a jump that then moves plausibly for ``confirm_cycles`` packets in a row, judged
against each other) is re-anchored there: the gate never refuses a consistent robot forever.
Pure: times are arguments.
"""

from __future__ import annotations

import math

import numpy as np

from fvs_rsi import rot3

_TOO_FAR = "RIst moved farther than the robot can"


class RistGate:
    __slots__ = (
        "_candidate",
        "_candidate_s",
        "_confirm",
        "_cycle_s",
        "_last",
        "_max_deg_s",
        "_max_m_s",
        "_reach_m",
        "_run",
        "last_s",
        "reanchored",
        "refused",
    )

    def __init__(
        self,
        reach_m: float,
        max_speed_m_s: float,
        max_speed_deg_s: float,
        cycle_s: float,
        confirm_cycles: int = 25,
    ) -> None:
        self._reach_m = reach_m
        self._max_m_s = max_speed_m_s
        self._max_deg_s = max_speed_deg_s
        self._cycle_s = cycle_s
        self._confirm = confirm_cycles
        self._last: rot3.Pose | None = None  # the last plausible T_base_tcp, floats, metres
        self.last_s: float | None = None
        self.refused = 0
        self.reanchored = 0  # jumps taken as real after confirm_cycles consistent packets
        self._candidate: rot3.Pose | None = None
        self._candidate_s = 0.0
        self._run = 0

    def reset(self) -> None:
        """A new session: the robot may be anywhere within reach."""
        self._last = None
        self.last_s = None
        self._candidate = None
        self._run = 0

    def check(
        self, now_s: float, t_base_tcp: np.ndarray | None, pose: rot3.Pose | None = None
    ) -> str | None:
        """None if usable (it becomes the last plausible pose), else why not (counted). A
        re-anchoring returns None and counts in ``reanchored``: the caller's pose history is
        from before the jump then. The pose as a 4x4 or as floats (``pose``, what the service
        passes: no 4x4 per packet)."""
        if pose is None:
            if t_base_tcp is None:
                raise ValueError("check needs the pose as a 4x4 or as floats")
            pose = rot3.of_rows(t_base_tcp.tolist())
        why = self._why(now_s, pose)
        if why is not None:
            if why != _TOO_FAR or not self._confirms(now_s, pose):
                self.refused += 1
                return why
            self.reanchored += 1
        self._last, self.last_s = pose, now_s
        self._candidate, self._run = None, 0
        return None

    @property
    def last_pose(self) -> rot3.Pose | None:
        """The last plausible T_base_tcp as floats (metres)."""
        return self._last

    @property
    def last_t(self) -> np.ndarray | None:
        """``last_pose`` as a 4x4."""
        return None if self._last is None else np.array(rot3.transform_rows(*self._last))

    def _why(self, now_s: float, pose: rot3.Pose) -> str | None:
        rot, (x, y, z) = pose
        # One sum is finite iff every term is, unless finite terms overflow it: then ask each.
        if not math.isfinite(sum(rot) + x + y + z) and not all(map(math.isfinite, (*rot, x, y, z))):
            return "RIst not finite"
        if math.hypot(x, y, z) > self._reach_m:
            return "RIst out of reach"
        if self._last is None or self.last_s is None:
            return None
        if self._moved_too_far(self._last, self.last_s, pose, now_s):
            return _TOO_FAR
        return None

    def _moved_too_far(self, pose0: rot3.Pose, s0: float, pose1: rot3.Pose, s1: float) -> bool:
        dt_s = max(0.0, s1 - s0) + self._cycle_s
        d_m = math.dist(pose0[1], pose1[1])
        d_deg = rot3.relative_angle_deg(pose0[0], pose1[0])
        return d_m > self._max_m_s * dt_s or d_deg > self._max_deg_s * dt_s

    def _confirms(self, now_s: float, pose: rot3.Pose) -> bool:
        c = self._candidate
        if c is not None and not self._moved_too_far(c, self._candidate_s, pose, now_s):
            self._run += 1
        else:
            self._run = 1
        self._candidate, self._candidate_s = pose, now_s
        return self._run >= self._confirm
