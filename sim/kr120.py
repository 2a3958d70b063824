"""KUKA KR 120 R2500 pro: axis data, forward and closed-form inverse kinematics (pure, metres).

Geometry (ROS-Industrial kuka_kr120_support, kr120r2500pro_macro.xacro), as OPW parameters of
an ortho-parallel arm with a spherical wrist: a1 = 0.35 m (A1 axis to A2 axis, along the arm),
a2 = -0.041 m (the A4 axis runs 41 mm *below* the A3 axis), b = 0 (no lateral offset),
c1 = 0.675 m (floor to A2), c2 = 1.15 m (A2 to A3), c3 = 1.0 m (A3 to the wrist centre, along
the upper arm), c4 = 0.215 m (wrist centre to flange).

Axis convention: the values are KUKA's axis angles exactly as the controller reports them in
AIPos/ASPos, which are also the URDF's joint values (ROS-Industrial's kuka_rsi_hw_interface maps
AIPos to the URDF joints with nothing but a degree-to-radian factor, and the URDF's limits are
KUKA's axis ranges). So:
- A1 turns about -Z of the robot root (positive A1 turns the arm clockwise seen from above);
- A2 = 0 and A3 = 0 stretch the arm horizontally along root +X; A2 = -90° stands the lower arm
  vertical; A2 and A3 turn about the arm's +Y (positive = down), so KUKA's home
  {A1 0, A2 -90, A3 90, A4 0, A5 0, A6 0} has the lower arm vertical and the upper arm
  horizontal, the flange 1.565 m ahead of and 1.784 m above the root;
- A4 and A6 turn about the upper arm's / flange's -X, A5 about +Y.

Flange frame as KUKA defines it (what RIst reports with no tool): origin on the flange face,
X out of the flange along A6's axis (KUKA's default tool direction), and at all axes 0 it is
parallel to the root frame. The URDF's tool0 (ROS convention, Z out of the flange) is this frame
rotated +90° about Y.

Inverse kinematics: closed form, up to 8 branches (front/back A1 x elbow up/down x wrist
flip), each axis turned by whole turns to within half a turn of the seed (the arm moves on
continuously, so a limit is crossed rather than jumped round); the branch reachable fastest
from the seed (largest axis move / that axis' speed) is chosen. At the wrist
singularity (A5 = 0: A4 and A6 collinear) A4 keeps the seed's value and A6 takes the rest; at
the shoulder singularity (wrist centre on the A1 axis) A1 keeps the seed's value.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from fvs_rsi.pose import make_transform, rot_x_deg, rot_y_deg, rot_z_deg

# Below these the wrist (|sin A5|) and shoulder (wrist centre distance from the A1 axis, m)
# are treated as singular: the free angle is taken from the seed. About sqrt(float eps): just
# above it A4 and A6 come from atan2 of values this small (error ~eps/|sin A5|), just below it
# the split between them is lost (error ~|sin A5|); both stay near 1e-8.
_WRIST_SINGULAR = 1e-8
_SHOULDER_SINGULAR_M = 1e-9
# The elbow's law-of-cosines value may leave [-1, 1] by rounding at the workspace boundary.
_ELBOW_ROUNDING = 1e-12


@dataclass(frozen=True, slots=True)
class AxisSpec:
    """One axis: software limits and maximum speed (degrees, degrees per second)."""

    name: str
    min_deg: float
    max_deg: float
    max_speed_deg_s: float


KR120_R2500_PRO_AXES: tuple[AxisSpec, ...] = (
    AxisSpec("A1", -185.0, 185.0, 156.0),
    AxisSpec("A2", -155.0, 35.0, 156.0),
    AxisSpec("A3", -130.0, 154.0, 156.0),
    AxisSpec("A4", -350.0, 350.0, 330.0),
    AxisSpec("A5", -130.0, 130.0, 330.0),
    AxisSpec("A6", -350.0, 350.0, 615.0),
)


@dataclass(frozen=True, slots=True)
class Kr120:
    """The arm: OPW lengths (m) and the axis table (configurable data; defaults = the table)."""

    a1_m: float = 0.35
    a2_m: float = -0.041
    c1_m: float = 0.675
    c2_m: float = 1.15
    c3_m: float = 1.0
    c4_m: float = 0.215
    axes: tuple[AxisSpec, ...] = field(default=KR120_R2500_PRO_AXES)

    def __post_init__(self) -> None:
        if len(self.axes) != 6:
            raise ValueError(f"the arm needs 6 axes, got {len(self.axes)}")
        for ax in self.axes:
            if not ax.min_deg < ax.max_deg or ax.max_speed_deg_s <= 0.0:
                raise ValueError(f"axis {ax.name}: need min < max and a positive speed")

    def forward(self, axes_deg: Sequence[float]) -> np.ndarray:
        """T_root_flange (4x4, metres) for axes A1..A6 in degrees."""
        q1, q2, q3, q4, q5, q6 = (float(v) for v in axes_deg)
        r_arm = rot_z_deg(-q1)
        p_a2 = np.array([0.0, 0.0, self.c1_m]) + r_arm[:, 0] * self.a1_m
        p_a3 = p_a2 + (r_arm @ rot_y_deg(q2))[:, 0] * self.c2_m
        r_03 = r_arm @ rot_y_deg(q2 + q3)
        p_wc = p_a3 + r_03 @ np.array([self.c3_m, 0.0, self.a2_m])
        r_06 = r_03 @ rot_x_deg(-q4) @ rot_y_deg(q5) @ rot_x_deg(-q6)
        return make_transform(r_06, p_wc + r_06[:, 0] * self.c4_m)

    def inverse_all(self, t_root_flange: np.ndarray, seed_deg: Sequence[float]) -> list[tuple]:
        """Every IK branch for the flange pose (degrees), each axis within half a turn of the
        seed's. Empty when the pose is out of reach."""
        rot = t_root_flange[:3, :3]
        p_wc = t_root_flange[:3, 3] - rot[:, 0] * self.c4_m
        seed = [math.radians(v) for v in seed_deg]
        radial = math.hypot(p_wc[0], p_wc[1])
        front = seed[0] if radial < _SHOULDER_SINGULAR_M else -math.atan2(p_wc[1], p_wc[0])
        # The back branch reaches over the top: A1 turned half a turn, the arm plane reversed.
        shoulders = ((front, radial), (front + math.pi, -radial))
        height = p_wc[2] - self.c1_m
        l3 = math.hypot(self.c3_m, self.a2_m)
        # Angle of the A3 -> wrist-centre vector in the upper arm's own X-Z plane (negative:
        # the wrist centre sits below the upper arm's axis line).
        phi = math.atan2(self.a2_m, self.c3_m)
        solutions: list[tuple] = []
        for q1, r_signed in shoulders:
            reach = r_signed - self.a1_m
            cos_elbow = (reach * reach + height * height - self.c2_m**2 - l3 * l3) / (
                2.0 * self.c2_m * l3
            )
            if abs(cos_elbow) > 1.0 + _ELBOW_ROUNDING:
                continue
            cos_elbow = max(-1.0, min(1.0, cos_elbow))
            for elbow in (math.acos(cos_elbow), -math.acos(cos_elbow)):
                # Planar angles th = -q (Ry(q) turns +X towards -Z): th2 is the lower arm's
                # elevation, th2 + th3 + phi the A3 -> wrist-centre direction.
                th2 = math.atan2(height, reach) - math.atan2(
                    l3 * math.sin(elbow), self.c2_m + l3 * math.cos(elbow)
                )
                q2 = -th2
                q3 = -(elbow - phi)
                r_36 = (rot_z_deg(-math.degrees(q1)) @ rot_y_deg(math.degrees(q2 + q3))).T @ rot
                for wrist in self._wrist_branches(r_36, seed[3]):
                    solutions.append((q1, q2, q3, *wrist))
        return [self._nearest_turn(sol, seed) for sol in solutions]

    def inverse(self, t_root_flange: np.ndarray, seed_deg: Sequence[float]) -> tuple | None:
        """The IK branch reachable fastest from the seed (degrees), or None out of reach.

        The result may break an axis range: the caller checks, so it can name the axis."""
        best: tuple | None = None
        best_time = math.inf
        for sol in self.inverse_all(t_root_flange, seed_deg):
            move_s = max(
                abs(q - s) / ax.max_speed_deg_s
                for q, s, ax in zip(sol, seed_deg, self.axes, strict=True)
            )
            if move_s < best_time:
                best, best_time = sol, move_s
        return best

    def _wrist_branches(self, r_36: np.ndarray, seed_q4: float) -> list[tuple[float, float, float]]:
        """(q4, q5, q6) in radians with Rx(-q4)·Ry(q5)·Rx(-q6) = r_36 (an X-Y-X Euler split)."""
        sin_q5 = math.hypot(r_36[0, 1], r_36[0, 2])
        q5 = math.atan2(sin_q5, r_36[0, 0])
        if sin_q5 < _WRIST_SINGULAR:
            # A4 and A6 collinear: only their sum (A5 straight) or difference (A5 folded back,
            # Ry(π)·Rx(c) = Rx(-c)·Ry(π)) is defined; keep A4 where it was.
            if r_36[0, 0] > 0.0:
                return [(seed_q4, 0.0, -math.atan2(-r_36[1, 2], r_36[1, 1]) - seed_q4)]
            return [(seed_q4, math.pi, math.atan2(r_36[1, 2], r_36[1, 1]) + seed_q4)]
        # Rx(a)·Ry(b)·Rx(c) has first row (cb, sb·sc, sb·cc) and first column (cb, sa·sb,
        # -ca·sb); here a = -q4, c = -q6.
        a = math.atan2(r_36[1, 0], -r_36[2, 0])
        c = math.atan2(r_36[0, 1], r_36[0, 2])
        # The flipped wrist: b -> -b, a -> a + π, c -> c + π.
        return [(-a, q5, -c), (-(a + math.pi), -q5, -(c + math.pi))]

    def _nearest_turn(self, sol_rad: tuple, seed_rad: Sequence[float]) -> tuple:
        """Each angle turned by whole turns to lie within half a turn of the seed's: the arm
        moves on continuously, so a step that crosses a software limit shows as crossing it."""
        out = []
        for q, s in zip(sol_rad, seed_rad, strict=True):
            q_deg, s_deg = math.degrees(q), math.degrees(s)
            out.append(q_deg + 360.0 * round((s_deg - q_deg) / 360.0))
        return tuple(out)
