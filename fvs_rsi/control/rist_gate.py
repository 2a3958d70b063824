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
        if math.dist(pose0[1], pose1[1]) > self._max_m_s * dt_s:
            return True
        max_deg = self._max_deg_s * dt_s
        if turn_bound_sq(pose0[0], pose1[0]) <= (0.999 * max_deg) ** 2:
            return False  # the exact angle is within the limit too: not built (issue 14)
        return rot3.relative_angle_deg(pose0[0], pose1[0]) > max_deg

    def _confirms(self, now_s: float, pose: rot3.Pose) -> bool:
        c = self._candidate
        if c is not None and not self._moved_too_far(c, self._candidate_s, pose, now_s):
            self._run += 1
        else:
            self._run = 1
        self._candidate, self._candidate_s = pose, now_s
        return self._run >= self._confirm


def turn_bound_sq(a: rot3.Rot, b: rot3.Rot) -> float:
    """The square of an upper bound (degrees) on the angle θ of aᵀ·b, from the entries'
    differences alone: no product of the matrices.

    For rotations ‖b − a‖²_F = 6 − 2·tr(aᵀ·b) = 4 − 4·cos θ = 8·sin²(θ/2), and sin x ≥ 2x/π on
    [0, π/2] (Jordan), so θ ≤ π·sin(θ/2) = π·‖b − a‖_F/(2√2): in degrees θ ≤ (90/√2)·‖b − a‖_F,
    whose square is 4050·‖b − a‖²_F. It is π/2 times θ near 0 (exact at 180°), and the gate's
    limit (robot_turn_rate · 8 ms, 2.9° by default) is tens of times a cycle's turn. It is
    taken only where it is 0.1 % inside the limit, far more than the float matrices' departure
    from orthonormal (1e-15) and the exact angle's own rounding, so where it is inside,
    relative_angle_deg is too and the gate decides as it would (tests/control/test_rist_gate.py).
    NaN if not finite."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    d0, d1, d2, d3, d4 = b0 - a0, b1 - a1, b2 - a2, b3 - a3, b4 - a4
    d5, d6, d7, d8 = b5 - a5, b6 - a6, b7 - a7, b8 - a8
    squares = d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4 + d5 * d5 + d6 * d6 + d7 * d7
    return 4050.0 * (squares + d8 * d8)
