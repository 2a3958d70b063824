"""Where the tool is relative to the hole, and the hole pose the servo drives on while inserting.

Frames (paper-notes.md): T_cam_hole has z along the hole axis into the wall; T_cam_tool (the
``[insertion] tool``) has its z along the insertion direction, origin at the tip. In the hole
frame the tip is at T_hole_tool = T_cam_hole⁻¹·T_cam_tool: its z is the depth past the wall
surface (negative in front of it), its distance from the z axis the lateral error, and the angle
between the two z axes the axis error.

The servo's target T_des puts the hole at the standoff on the tool's axis (InsertionConfig
.target). Two changes to the measured pose make it drive the task:

- untwist: a round hole has no angle about its own axis, but the hole frame fixes one (from a
  reference direction). The paper's servo leaves the camera's rotation about its optical axis
  free, so with the tool off the optical axis (0.15 m) e = 0 can leave the hole rotated about
  the optical axis, its axis millimetres from the tool's (5 mm in the paper's scenario). Turning
  the measured frame about its own axis to T_des's angle (zero twist between them) leaves e = 0
  only where the hole is on the tool's axis: same position, same axis, any twist.
- shift: moving the pose s along its own axis (T_cam_hole·Trans(0, 0, s)) makes the servo's
  goal the pose with the tip s further along the hole axis.
"""

from __future__ import annotations

import math

import numpy as np


def tip_in_hole(t_cam_hole: np.ndarray, t_cam_tool: np.ndarray) -> tuple[float, float, float]:
    """(lateral_m, axis_deg, depth_m) of the tool tip in the hole frame."""
    r = t_cam_hole[:3, :3]
    p = r.T @ (t_cam_tool[:3, 3] - t_cam_hole[:3, 3])
    tool_z = r.T @ t_cam_tool[:3, 2]
    axis_deg = math.degrees(math.acos(max(-1.0, min(1.0, float(tool_z[2])))))
    return math.hypot(float(p[0]), float(p[1])), axis_deg, float(p[2])


def untwisted(t_cam_hole: np.ndarray, r_des: np.ndarray) -> np.ndarray:
    """The hole pose turned about its own axis so that R_des⁻¹·R has no twist about z.

    The twist of M = R_des⁻¹·R about z (swing-twist, M = swing·Rz(γ)) is γ = 2·atan2(q_z, q_w)
    = atan2(M10 − M01, M00 + M11); right-multiplying by Rz(−γ) removes it."""
    m = r_des.T @ t_cam_hole[:3, :3]
    gamma = math.atan2(m[1, 0] - m[0, 1], m[0, 0] + m[1, 1])
    cg, sg = math.cos(gamma), math.sin(gamma)
    out = t_cam_hole.copy()
    out[:3, :3] = t_cam_hole[:3, :3] @ np.array(((cg, sg, 0.0), (-sg, cg, 0.0), (0.0, 0.0, 1.0)))
    return out


def shifted(t_cam_hole: np.ndarray, s_m: float) -> np.ndarray:
    """The pose moved ``s_m`` along its own z axis: T_cam_hole·Trans(0, 0, s)."""
    out = t_cam_hole.copy()
    out[:3, 3] = t_cam_hole[:3, 3] + s_m * t_cam_hole[:3, 2]
    return out
