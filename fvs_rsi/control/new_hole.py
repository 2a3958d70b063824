"""A hole estimate that jumped and stayed there is a new hole: stop, settle, approach from rest.

The fusion accepts a jump beyond max_jump_m / max_jump_deg once ``confirm_frames`` frames agree
(a second hole, a reflection, or a first estimate that was wrong). Driving on straight away
would turn the step towards the new goal at speed; the smoothing stage bounds how fast it
turns, but a reversal at 50 mm/s is still a reversal. So the servo's goal is taken as new:

    jump seen → doubt ("new hole") until the sent step is zero (the ramps bring it down at the
    configured deceleration) → ``settle_cycles`` more cycles at rest → trusted again, and the
    supervisor ramps up from rest towards the new hole.

Compared in BASE (T_base_hole), where a still hole does not move with the robot. Pure.
"""

from __future__ import annotations

import math

from fvs_rsi import rot3


class NewHoleGate:
    __slots__ = ("_jump_deg", "_jump_m", "_reference", "_settle", "_settled", "new_holes")

    def __init__(self, max_jump_m: float, max_jump_deg: float, settle_cycles: int) -> None:
        self._jump_m = max_jump_m
        self._jump_deg = max_jump_deg
        self._settle = settle_cycles
        self._reference: rot3.Pose | None = None  # the hole being approached, T_base_hole
        self._settled: int | None = None  # cycles at rest since the jump (None: no jump)
        self.new_holes = 0

    def reset(self) -> None:
        self._reference = None
        self._settled = None

    def check(self, t_base_hole: rot3.Pose, at_rest: bool) -> str | None:
        """Once per cycle with the hole the servo is about to drive on (floats, metres), and
        whether the last sent step was zero. None: drive on it; otherwise why not yet."""
        ref = self._reference
        rot, p = t_base_hole
        values = (*rot, *p)
        # One sum is finite iff every term is, unless finite terms overflow it: then ask each.
        finite = math.isfinite(sum(values)) or all(map(math.isfinite, values))
        if ref is None or not finite:
            self._reference = t_base_hole
            return None
        # The very estimate of the last cycle (fusion hands the same object on until the next
        # accepted frame) has not moved: 0 m, and 0° to rounding, under any limit [vision] allows.
        if t_base_hole is not ref:
            moved_m = math.dist(ref[1], p)
            turned_deg = rot3.relative_angle_deg(ref[0], rot)
            if moved_m > self._jump_m or turned_deg > self._jump_deg:
                self.new_holes += 1
                self._settled = 0
        # Small moves (noise, the estimate refining) follow the hole; a jump restarts settling.
        self._reference = t_base_hole
        if self._settled is None:
            return None
        if at_rest:
            self._settled += 1
        if self._settled > self._settle:
            self._settled = None
            return None
        return "new hole estimate: stopping to approach it from rest"
