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

from fvs_rsi import rot3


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
    """R = Rz(A)·Ry(B)·Rx(C) (written out in rot3; one allocation, no matrix products)."""
    return np.array(rot3.from_abc_deg(a_deg, b_deg, c_deg)).reshape(3, 3)


def matrix_to_abc(rot: np.ndarray | Sequence[Sequence[float]]) -> tuple[float, float, float]:
    """KUKA A, B, C in degrees (A, C in [-180, 180], B in [-90, 90]) of a rotation matrix.

    At gimbal lock (B = ±90°) A takes the whole rotation about the common axis; the angles are
    one of infinitely many valid readings there, and the matrix round trip stays exact (rot3)."""
    # Nested lists index several times faster than numpy's per-element access.
    rows = rot.tolist() if isinstance(rot, np.ndarray) else rot
    return rot3.to_abc_deg(rot3.of_rows([list(r[:3]) for r in rows[:3]])[0])


def make_transform(rot: np.ndarray, trans: Sequence[float] | np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rot
    t[:3, 3] = trans
    return t


def pose_to_matrix(
    x: float, y: float, z: float, a_deg: float, b_deg: float, c_deg: float
) -> np.ndarray:
    """Homogeneous transform of a KUKA frame (X Y Z, A B C)."""
    return np.array(rot3.transform_rows(rot3.from_abc_deg(a_deg, b_deg, c_deg), (x, y, z)))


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
    """Rodrigues: rotation by |w| radians about w/|w| (exact for any size, identity at 0;
    written out in rot3)."""
    w = rot3.from_rotvec(float(rotvec[0]), float(rotvec[1]), float(rotvec[2]))
    return np.array(w).reshape(3, 3)


def matrix_to_rotvec(rot: np.ndarray) -> np.ndarray:
    """Rotation vector (axis · angle in radians, angle in [0, π]) of a rotation matrix."""
    # R = cos θ·I + sin θ·[k]× + (1 − cos θ)·k·kᵀ: the skew part gives sin θ·k, the trace cos θ.
    vee = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    sin_theta = 0.5 * math.sqrt(float(vee @ vee))
    cos_theta = 0.5 * (float(np.trace(rot)) - 1.0)
    # atan2 of both keeps θ accurate at every angle (acos of the trace alone loses half the
    # digits near 0 and near π).
    theta = math.atan2(sin_theta, cos_theta)
    if cos_theta >= 0.0:
        # θ <= 90°: the skew part carries the axis well; θ/sin θ -> 1 as θ -> 0.
        if sin_theta == 0.0:
            return np.zeros(3)
        return vee * (0.5 * theta / sin_theta)
    # θ > 90°: the skew part fades (sin θ -> 0 at π) but the symmetric part
    # (R + Rᵀ)/2 − cos θ·I = (1 − cos θ)·k·kᵀ does not; its largest column is the axis times
    # |k_i|. The skew part then only fixes the axis's sign (either sign is right at exactly π).
    kk = (0.5 * (rot + rot.T) - cos_theta * np.eye(3)) / (1.0 - cos_theta)
    col = int(np.argmax(np.diag(kk)))
    axis = kk[:, col] / math.sqrt(kk[col, col])
    if float(axis @ vee) < 0.0:
        axis = -axis
    return axis * theta


def rotation_angle_deg(rot: np.ndarray) -> float:
    """Angle of a rotation (0..180°), robust for tiny angles (uses the skew part, not acos)."""
    return rot3.angle_deg(rot3.of_rows(rot.tolist())[0])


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
