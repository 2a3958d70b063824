"""One cycle of the feature-based visual servo: measured hole pose in, limited camera step out.

    T_cam_hole -> p1, p2 -> e -> Δx = J⁻¹·e (Newton) -> β limiter -> camera step

The step is a camera motion in the camera's *current* frame, what the camera should do this
cycle: T_cam_cam' = [Rot(drot_rad), dp_m] (dp_m metres; drot_rad a rotation vector in radians,
(Δc, Δb, 0): no rotation about the optical axis). correction.py turns it into the robot's RKorr.

Pure: no I/O, no clock; the only state is the limiter's previous step (acceleration limit).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from fvs_rsi import rot3
from fvs_rsi.config import ControlConfig, TargetConfig
from fvs_rsi.control.features import Error5, FeaturePoints, Vec3, desired_transform, error_vector
from fvs_rsi.control.jacobian import Step5, newton_step
from fvs_rsi.control.limiter import StepLimiter

# The servo refuses to step when D's axis is this far or further from the optical axis. det J
# = (L·cos tilt)² vanishes at 90° and e cannot tell D from its mirror image looking the other way
# (tilt 180°), to which Newton would happily converge; no depth camera sees a hole from there.
MAX_AXIS_TILT_DEG = 80.0
_MIN_AXIS_COS = math.cos(math.radians(MAX_AXIS_TILT_DEG))

_NAN5: Error5 = (math.nan, math.nan, math.nan, math.nan, math.nan)


# A NamedTuple, not a frozen dataclass: as immutable, and built in a quarter of the time (one
# or more a packet, issue 14).
class ServoStep(NamedTuple):
    """What one cycle gives. When there is no step (``problem`` says why) dp and drot are
    None: the caller treats it like a missing pose (the supervisor ramps down)."""

    error: Error5  # e = (p1x, p2x, p1y, p2y, p1z), metres; NaN if T_cam_hole was not finite
    dp: Vec3 | None  # camera translation step, current camera frame, metres
    drot: Vec3 | None  # camera rotation step, rotation vector, radians (z = 0)
    newton: Step5 | None  # the unlimited Newton step Δx = J⁻¹·e: m, m, m, rad, rad
    problem: str | None = None

    @property
    def ok(self) -> bool:
        return self.problem is None

    @property
    def dp_m(self) -> np.ndarray | None:
        """``dp`` as a numpy vector."""
        return None if self.dp is None else np.array(self.dp)

    @property
    def drot_rad(self) -> np.ndarray | None:
        """``drot`` as a numpy vector."""
        return None if self.drot is None else np.array(self.drot)


class FeatureServo:
    __slots__ = ("_axis_length_m", "_limiter", "_points", "t_des")

    def __init__(self, control: ControlConfig, target: TargetConfig) -> None:
        self.t_des = desired_transform(target)
        self._axis_length_m = control.axis_length
        self._points = FeaturePoints(self.t_des, control.axis_length)
        self._limiter = StepLimiter(control)

    def reset(self) -> None:
        """Forget the previous step (a new session starts from rest)."""
        self._limiter.reset()

    def step(self, t_cam_hole: np.ndarray | None, cam_hole: rot3.Pose | None = None) -> ServoStep:
        """One cycle on the measured T_cam_hole, as a 4x4 or as floats (``cam_hole``, what the
        service passes)."""
        if cam_hole is None:
            if t_cam_hole is None:
                raise ValueError("step needs T_cam_hole as a 4x4 or as floats")
            cam_hole = rot3.of_rows(t_cam_hole.tolist())
        p1, p2 = self._points.points_of(cam_hole)
        e = error_vector(p1, p2)
        # NaN and inf reach every point coordinate (NaN·0 is NaN), so one sum checks them all.
        (p1x, p1y, p1z), (p2x, p2y, p2z) = p1, p2
        if not math.isfinite((p1x + p1y + p1z) + (p2x + p2y + p2z)):
            self._limiter.reset()
            return ServoStep(_NAN5, None, None, None, "hole pose is not finite")
        axis_cos = (p2[2] - p1[2]) / self._axis_length_m
        if axis_cos < _MIN_AXIS_COS:
            self._limiter.reset()
            tilt_deg = math.degrees(math.acos(max(-1.0, min(1.0, axis_cos))))
            return ServoStep(
                e, None, None, None, f"desired axis {tilt_deg:.0f} deg off the optical axis"
            )
        newton = newton_step(p1, p2, e)
        x, y, z, b, c = newton
        dt, dr = self._limiter.limit((x, y, z), (c, b, 0.0))
        return ServoStep(e, dt, dr, newton)
