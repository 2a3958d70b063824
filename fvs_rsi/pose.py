"""Rigid-body pose math in KUKA's conventions (pure, numpy).

A pose is a 4x4 homogeneous transform ``T_a_b``: it maps coordinates in frame b to frame a
(``p_a = T_a_b @ p_b``), so ``T_a_c = T_a_b @ T_b_c``. Rotations are 3x3 matrices; Euler angles
appear only at the edges (config files, the RSI wire) and are converted at once.

KUKA's A B C: R = Rz(A)·Ry(B)·Rx(C), angles in degrees (A about Z, B about Y, C about X).
Lengths are whatever unit the caller uses (metres inside the service, mm on the wire); the
functions here never scale lengths.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

# Below this |cos B| the Z-Y-X decomposition is at gimbal lock (B = ±90°): A and C are no longer
# separable, so A takes the whole rotation about the common axis and C is 0. The round trip of the
# *matrix* stays exact; the angles are one of infinitely many valid readings.
_GIMBAL_EPS = 1e-9


def rot_x_deg(angle_deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y_deg(angle_deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z_deg(angle_deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def abc_to_matrix(a_deg: float, b_deg: float, c_deg: float) -> np.ndarray:
    """R = Rz(A)·Ry(B)·Rx(C), written out (one allocation, no matrix products)."""
    ca, sa = math.cos(math.radians(a_deg)), math.sin(math.radians(a_deg))
    cb, sb = math.cos(math.radians(b_deg)), math.sin(math.radians(b_deg))
    cc, sc = math.cos(math.radians(c_deg)), math.sin(math.radians(c_deg))
    return np.array(
        [
            [ca * cb, ca * sb * sc - sa * cc, ca * sb * cc + sa * sc],
            [sa * cb, sa * sb * sc + ca * cc, sa * sb * cc - ca * sc],
            [-sb, cb * sc, cb * cc],
        ]
    )


def matrix_to_abc(rot: np.ndarray) -> tuple[float, float, float]:
    """KUKA A, B, C in degrees (A, C in (-180, 180], B in [-90, 90]) of a rotation matrix."""
    r = rot
    # cos B from the first column's XY part keeps full precision near B = ±90°, where asin(-r20)
    # would lose half the digits.
    cb = math.hypot(r[0][0], r[1][0])
    b = math.atan2(-r[2][0], cb)
    if cb > _GIMBAL_EPS:
        a = math.atan2(r[1][0], r[0][0])
        c = math.atan2(r[2][1], r[2][2])
    else:
        # sin B = ±1: R = Rz(A ∓ C)·Ry(±90°) only through A ∓ C; choose C = 0.
        a = math.atan2(-r[0][1], r[1][1])
        c = 0.0
    return math.degrees(a), math.degrees(b), math.degrees(c)


def make_transform(rot: np.ndarray, trans: Sequence[float] | np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rot
    t[:3, 3] = trans
    return t


def pose_to_matrix(x: float, y: float, z: float, a_deg: float, b_deg: float, c_deg: float) -> np.ndarray:
    """Homogeneous transform of a KUKA frame (X Y Z, A B C)."""
    return make_transform(abc_to_matrix(a_deg, b_deg, c_deg), (x, y, z))


def matrix_to_pose(t: np.ndarray) -> tuple[float, float, float, float, float, float]:
    a, b, c = matrix_to_abc(t[:3, :3])
    return float(t[0, 3]), float(t[1, 3]), float(t[2, 3]), a, b, c


def invert(t: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform (transpose the rotation; no general matrix inverse)."""
    r_t = t[:3, :3].T
    out = np.eye(4)
    out[:3, :3] = r_t
    out[:3, 3] = -r_t @ t[:3, 3]
    return out


def rotvec_to_matrix(rotvec: Sequence[float] | np.ndarray) -> np.ndarray:
    """Rodrigues: rotation by |w| radians about w/|w| (exact for any size, identity at 0)."""
    w = np.asarray(rotvec, dtype=float)
    theta = math.sqrt(float(w @ w))
    if theta < 1e-12:
        # First order is exact to the float precision there.
        return np.eye(3) + _skew(w)
    k = _skew(w / theta)
    return np.eye(3) + math.sin(theta) * k + (1.0 - math.cos(theta)) * (k @ k)


def matrix_to_rotvec(rot: np.ndarray) -> np.ndarray:
    """Rotation vector (axis · angle in radians, angle in [0, π]) of a rotation matrix."""
    cos_theta = max(-1.0, min(1.0, (float(np.trace(rot)) - 1.0) * 0.5))
    theta = math.acos(cos_theta)
    vee = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    if theta < 1e-6:
        return 0.5 * vee
    if math.pi - theta > 1e-6:
        return vee * (theta / (2.0 * math.sin(theta)))
    # Near π the skew part vanishes; the axis comes from the symmetric part R = 2·k·kᵀ − I.
    sym = (rot + np.eye(3)) * 0.5
    col = int(np.argmax(np.diag(sym)))
    axis = sym[:, col] / math.sqrt(max(sym[col, col], 1e-300))
    return axis * theta


def rotation_angle_deg(rot: np.ndarray) -> float:
    """Angle of a rotation (0..180°), robust for tiny angles (uses the skew part, not acos)."""
    return math.degrees(float(np.linalg.norm(matrix_to_rotvec(rot))))


def angle_between_deg(u: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray) -> float:
    """Angle between two vectors, by atan2 of |u×v| and u·v (accurate near 0° and 180°)."""
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    return math.degrees(math.atan2(float(np.linalg.norm(np.cross(u, v))), float(u @ v)))


def interpolate(t0: np.ndarray, t1: np.ndarray, s: float) -> np.ndarray:
    """Pose at fraction s between t0 (s = 0) and t1 (s = 1): linear in position, geodesic in
    rotation (t0's rotation times a fraction of the relative rotation vector)."""
    rel = t0[:3, :3].T @ t1[:3, :3]
    rot = t0[:3, :3] @ rotvec_to_matrix(s * matrix_to_rotvec(rel))
    return make_transform(rot, (1.0 - s) * t0[:3, 3] + s * t1[:3, 3])


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
