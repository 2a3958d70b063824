"""The paper's experiment placed in a robot cell: where the robot starts, where the wall is.

The paper gives only camera-relative poses: the hole starts at T_cam_hole = (0.11, 0.005, 0.9 m,
a = 0, b = 8°, c = 27°) and should end at (0, 0.15, 0.6 m, b = c = 0). To run that against the KR
120 emulator we choose a start for the flange and a camera mount, and put the hole where the
camera would then see it:

- flange start (KUKA FLANGE frame in BASE): X 1400 mm, Y 0, Z 1200 mm, A = B = C = 0 — flange X
  (the tool direction) along base +X, forearm tilted so the wrist is not at its A5 = 0
  singularity;
- camera mount: 80 mm out of the flange along its X, turned B = 90° so that the optical axis
  (camera z) runs out of the flange (camera x = base −Z, "down"; camera y = base +Y);
- T_base_hole = T_base_flange · T_flange_cam · T_cam_hole(start), with the hole's rotation about
  its own axis then fixed by the reference direction (base −Z projected onto the wall), which is
  what the detector reports. The hole's position and axis are exactly the paper's; its angle
  about the axis is the one the reference direction implies.
"""

from __future__ import annotations

import numpy as np

from fvs_rsi.config import MountConfig, PoseConfig
from fvs_rsi.pose import invert, make_transform, matrix_to_pose, pose_to_matrix

PAPER_START_HOLE_IN_CAMERA = (0.11, 0.005, 0.9, 0.0, 8.0, 27.0)  # m, deg
FLANGE_START_MM_DEG = (1400.0, 0.0, 1200.0, 0.0, 0.0, 0.0)
CAMERA_MOUNT = MountConfig(x=0.08, y=0.0, z=0.0, a=0.0, b=90.0, c=0.0)
REFERENCE_DIR_BASE = np.array([0.0, 0.0, -1.0])


def flange_start_matrix() -> np.ndarray:
    x, y, z, a, b, c = FLANGE_START_MM_DEG
    return pose_to_matrix(x * 1e-3, y * 1e-3, z * 1e-3, a, b, c)


def flange_start_mm_deg(t_tcp_cam: np.ndarray | None = None) -> tuple[float, ...]:
    """The flange start for a camera truly mounted at ``t_tcp_cam``: the one that puts that
    camera where the scenario's camera starts (same wall, same view; default: FLANGE_START)."""
    if t_tcp_cam is None:
        return FLANGE_START_MM_DEG
    start = flange_start_matrix() @ mount_matrix() @ invert(t_tcp_cam)
    x, y, z, a, b, c = matrix_to_pose(start)
    return (x * 1e3, y * 1e3, z * 1e3, a, b, c)


def mount_matrix() -> np.ndarray:
    m = CAMERA_MOUNT
    return m.matrix()


def hole_with_reference_x(t_base_hole: np.ndarray, reference_base: np.ndarray) -> np.ndarray:
    """The same hole (origin, axis) with its x axis = the reference direction projected onto
    the wall plane (the convention of the hole frame; see paper-notes.md)."""
    z = t_base_hole[:3, 2]
    x = reference_base - float(reference_base @ z) * z
    x = x / np.linalg.norm(x)
    return make_transform(np.column_stack((x, np.cross(z, x), z)), t_base_hole[:3, 3])


def hole_in_base() -> np.ndarray:
    t_cam_hole = pose_to_matrix(*PAPER_START_HOLE_IN_CAMERA)
    t_base_hole = flange_start_matrix() @ mount_matrix() @ t_cam_hole
    return hole_with_reference_x(t_base_hole, REFERENCE_DIR_BASE)


def hole_pose_config() -> PoseConfig:
    x, y, z, a, b, c = matrix_to_pose(hole_in_base())
    return PoseConfig(x=x, y=y, z=z, a=a, b=b, c=c)
