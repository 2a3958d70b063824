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
    """(lateral_m, axis_deg, depth_m) of the tool tip in the hole frame. Plain floats: this runs
    every 4 ms cycle of the task, where numpy's per-call cost on 3-vectors dominates."""
    (r00, r01, r02, hx), (r10, r11, r12, hy), (r20, r21, r22, hz) = t_cam_hole[:3].tolist()
    (_, _, zx, tx), (_, _, zy, ty), (_, _, zz, tz) = t_cam_tool[:3].tolist()
    dx, dy, dz = tx - hx, ty - hy, tz - hz
    # R_cam_hole^T·(tip − hole) and R_cam_hole^T·z_tool: the hole frame's rows are R's columns.
    px = r00 * dx + r10 * dy + r20 * dz
    py = r01 * dx + r11 * dy + r21 * dz
    pz = r02 * dx + r12 * dy + r22 * dz
    cos_axis = r02 * zx + r12 * zy + r22 * zz
    axis_deg = math.degrees(math.acos(max(-1.0, min(1.0, cos_axis))))
    return math.hypot(px, py), axis_deg, pz


def servo_goal(t_cam_hole: np.ndarray, r_des: np.ndarray, s_m: float) -> np.ndarray:
    """The pose the servo drives on: untwisted towards ``r_des``, then shifted ``s_m`` along
    its own axis (see the module docstring).

    Untwist: the twist of M = R_des⁻¹·R about z (swing-twist, M = swing·Rz(γ)) is
    γ = 2·atan2(q_z, q_w) = atan2(M10 − M01, M00 + M11); R·Rz(−γ) removes it, which changes
    only R's first two columns. Shift: T·Trans(0, 0, s) moves the origin by s·z."""
    r = t_cam_hole[:3, :3]
    m = r_des.T @ r
    gamma = math.atan2(m[1, 0] - m[0, 1], m[0, 0] + m[1, 1])
    cg, sg = math.cos(gamma), math.sin(gamma)
    out = t_cam_hole.copy()
    out[:3, 0] = cg * r[:, 0] - sg * r[:, 1]
    out[:3, 1] = sg * r[:, 0] + cg * r[:, 1]
    out[:3, 3] += s_m * r[:, 2]
    return out
