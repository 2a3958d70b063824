"""The last smoothness stage: the commanded step vector changes by at most decel·τ² a cycle.

Every cause upstream (a new target, a new hole estimate, an implausible RIst, the supervisor's
ramps and stops, the envelope, a shutdown signal) only proposes a camera-frame step; this stage
decides how much of the *change* from the step sent in the previous cycle is let through:

    Δ = proposed − previous,   s = min(1, dv/|Δ_t|, dw/|Δ_r|),   sent = previous + s·Δ

with dv = decel·τ² (m per cycle per cycle, 8 µm at 0.5 m/s² and 4 ms) and dw = alpha_decel·τ²
(rad). The common factor s keeps the direction of the 6-vector change, so a reversal becomes a
straight line through zero at the configured deceleration, never a turn at speed. Translation
and rotation are the camera's own (current camera frame), the quantities the robot's motion
per cycle is judged by.

Both ends lie inside the velocity limits (the caller fits the proposal first), and the limits
are balls, so every point between them does too: the sent step satisfies the speed limit *and*
the change bound. After a cycle the robot did not apply (a late or zero answer, HOLDON = 0)
the previous step is zero: ``robot_stood_still()``.

Pure: no clock; steps are three floats (Vec3), in and out.
"""

from __future__ import annotations

import math

from fvs_rsi.control.features import Vec3

_hypot = math.hypot  # |v| of a 3-vector as hypot(*v): no Python frame per norm
_ZERO3: Vec3 = (0.0, 0.0, 0.0)


class StepSmoother:
    """Rate limit on the change of the camera step; keeps the last step it let through."""

    __slots__ = ("_dv_m", "_dw_rad", "last_dp_m", "last_drot_rad")

    def __init__(self, cycle_s: float, decel: float, alpha_decel_deg: float) -> None:
        self._dv_m = decel * cycle_s * cycle_s
        self._dw_rad = math.radians(alpha_decel_deg) * cycle_s * cycle_s
        self.last_dp_m: Vec3 = _ZERO3
        self.last_drot_rad: Vec3 = _ZERO3

    @property
    def max_change_m(self) -> float:
        return self._dv_m

    @property
    def max_change_rad(self) -> float:
        return self._dw_rad

    @property
    def at_rest(self) -> bool:
        return not (any(self.last_dp_m) or any(self.last_drot_rad))

    def robot_stood_still(self) -> None:
        self.last_dp_m = _ZERO3
        self.last_drot_rad = _ZERO3

    def brake_cycles(self) -> int:
        """Cycles from the last step down to rest at the configured rate."""
        n_t = _hypot(*self.last_dp_m) / self._dv_m
        n_r = _hypot(*self.last_drot_rad) / self._dw_rad
        return math.ceil(max(n_t, n_r))

    def step(self, dp_m: Vec3, drot_rad: Vec3) -> tuple[Vec3, Vec3]:
        """The step to send: ``(dp_m, drot_rad)`` moved towards by at most the bound (the
        same objects when the whole change is let through)."""
        lt, lr = self.last_dp_m, self.last_drot_rad
        d_t = (dp_m[0] - lt[0], dp_m[1] - lt[1], dp_m[2] - lt[2])
        d_r = (drot_rad[0] - lr[0], drot_rad[1] - lr[1], drot_rad[2] - lr[2])
        # s = min(1, dv/|Δ_t|, dw/|Δ_r|), each ratio only where the change exceeds its bound
        s = 1.0
        change_t, change_r = _hypot(*d_t), _hypot(*d_r)
        if change_t > self._dv_m:
            s = self._dv_m / change_t
        if change_r > self._dw_rad:
            s = min(s, self._dw_rad / change_r)
        if s >= 1.0:
            out_t, out_r = dp_m, drot_rad
        else:
            out_t = (lt[0] + s * d_t[0], lt[1] + s * d_t[1], lt[2] + s * d_t[2])
            out_r = (lr[0] + s * d_r[0], lr[1] + s * d_r[1], lr[2] + s * d_r[2])
        self.last_dp_m = out_t
        self.last_drot_rad = out_r
        return out_t, out_r
