"""The paper's visual features: two points on the desired camera axis, three camera planes.

Frames (see the project's paper notes): the camera frame has z along the optical axis, x right,
y down; the hole frame has its origin at the hole's centre and z along the hole axis into the
wall. ``T_cam_hole`` is the measured hole pose in the camera frame, ``T_des`` the desired one.

D is the camera pose that would see the hole at ``T_des``. Expressed in the current camera frame,
``T_cam_D = T_cam_hole · T_des⁻¹``. Because D is fixed to the hole, its origin and z axis are
constant vectors in the hole frame, ``q = T_des⁻¹ · 0`` and ``u = R_des⁻¹ · z``, so each cycle
needs only ``p1 = R·q + t`` and ``z_D = R·u`` with (R, t) = T_cam_hole, not a 4x4 product.

- p1 = origin of D, p2 = p1 + L·z_D (L = ``[control] axis_length``, metres), both in the current
  camera frame: two points on the axis the optical axis should lie on;
- the planes are the camera frame's YZ, XZ and XY planes (normals x, y, z), so the point-to-plane
  distances are plain coordinates: e = (p1x, p2x, p1y, p2y, p1z), metres.

e = 0 exactly when the camera is at D up to a rotation about its optical axis (not controlled) —
or at D's mirror image looking the other way (z_D = −z), which the servo refuses (see servo.py).

The hot path works on plain floats: for 3-vectors that is several times faster than numpy.
"""

from __future__ import annotations

import numpy as np

from fvs_rsi import rot3
from fvs_rsi.config import TargetConfig
from fvs_rsi.pose import invert, pose_to_matrix

Vec3 = tuple[float, float, float]
Error5 = tuple[float, float, float, float, float]


def desired_transform(target: TargetConfig) -> np.ndarray:
    """T_des, the desired hole pose in the camera frame ([target]: x y z m, b c deg, a = 0)."""
    return pose_to_matrix(target.x, target.y, target.z, 0.0, target.b, target.c)


class FeaturePoints:
    """p1 and p2 (metres, current camera frame) from a measured T_cam_hole."""

    __slots__ = ("_q", "_u")

    def __init__(self, t_des: np.ndarray, axis_length_m: float) -> None:
        t_hole_d = invert(t_des)
        # D's origin and the point L further along its z axis, both fixed in the hole frame.
        qx, qy, qz = t_hole_d[:3, 3].tolist()
        ux, uy, uz = (axis_length_m * t_hole_d[:3, 2]).tolist()
        self._q: Vec3 = (qx, qy, qz)
        self._u: Vec3 = (ux, uy, uz)

    def points(self, t_cam_hole: np.ndarray) -> tuple[Vec3, Vec3]:
        return self.points_of(rot3.of_rows(t_cam_hole.tolist()))

    def points_of(self, cam_hole: rot3.Pose) -> tuple[Vec3, Vec3]:
        """``points`` of T_cam_hole as floats."""
        (r00, r01, r02, r10, r11, r12, r20, r21, r22), (tx, ty, tz) = cam_hole
        qx, qy, qz = self._q
        ux, uy, uz = self._u
        p1x = r00 * qx + r01 * qy + r02 * qz + tx
        p1y = r10 * qx + r11 * qy + r12 * qz + ty
        p1z = r20 * qx + r21 * qy + r22 * qz + tz
        p1 = (p1x, p1y, p1z)
        p2 = (
            p1x + r00 * ux + r01 * uy + r02 * uz,
            p1y + r10 * ux + r11 * uy + r12 * uz,
            p1z + r20 * ux + r21 * uy + r22 * uz,
        )
        return p1, p2


def error_vector(p1: Vec3, p2: Vec3) -> Error5:
    """e = (n1·p1, n1·p2, n2·p1, n2·p2, n3·p1) = (p1x, p2x, p1y, p2y, p1z), metres."""
    return (p1[0], p2[0], p1[1], p2[1], p1[2])
