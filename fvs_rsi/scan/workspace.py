"""Can the robot take the camera to every viewpoint? Checked before anything moves (pure).

The viewpoints are camera poses relative to the hole; with the hole's pose in BASE and the
camera mount they become TCP poses, and each is put to a list of checks (the RSI correction
envelope here; the composition root adds the arm's reach where it has a model of the arm). The
first viewpoint that fails stops the scan with one line naming it and the reason.

Where the camera will be. The servo sets the camera's position and optical axis; its roll about
the optical axis is not controlled, so it stays roughly what it was when the servo started: the
predicted orientation is the start orientation turned by the smallest rotation that brings its
optical axis onto the viewpoint's. Offline (no start) the viewpoint's own roll is used.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from fvs_rsi.config import PoscorrLimits
from fvs_rsi.control.rkorr import CorrectionFrame
from fvs_rsi.pose import invert, make_transform, rotation_angle_deg, rotvec_to_matrix
from fvs_rsi.scan.grid import GridError, Viewpoint

# T_base_tcp -> why the robot cannot be there, or None.
TcpCheck = Callable[[np.ndarray], str | None]


def swing(from_axis: np.ndarray, to_axis: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector ``from_axis`` onto ``to_axis``."""
    cross = np.cross(from_axis, to_axis)
    sin_a = float(np.linalg.norm(cross))
    angle = math.atan2(sin_a, float(from_axis @ to_axis))
    if sin_a == 0.0:
        return np.eye(3)  # parallel (antiparallel is no camera pose a scan can ask for)
    return rotvec_to_matrix(cross / sin_a * angle)


def camera_pose_at(
    viewpoint: Viewpoint, t_base_hole: np.ndarray, r_base_cam_start: np.ndarray | None = None
) -> np.ndarray:
    """T_base_cam at the viewpoint; with the start orientation, with the roll the servo keeps."""
    nominal = t_base_hole @ viewpoint.t_hole_cam()
    if r_base_cam_start is None:
        return nominal
    rot = swing(r_base_cam_start[:, 2], nominal[:3, 2]) @ r_base_cam_start
    return make_transform(rot, nominal[:3, 3])


def envelope_check(
    t_base_tcp_start: np.ndarray, limits: PoscorrLimits, frame: CorrectionFrame
) -> TcpCheck:
    """The POSCORR envelope ([rsi.poscorr]): the correction accumulated from the RSI start,
    summed as the robot sums it (BASE: p − p0 and R·R0ᵀ; TOOL: T0⁻¹·T), within the limits."""

    def check(t_base_tcp: np.ndarray) -> str | None:
        if frame == "base":
            dp = t_base_tcp[:3, 3] - t_base_tcp_start[:3, 3]
            drot = t_base_tcp[:3, :3] @ t_base_tcp_start[:3, :3].T
        else:
            acc = invert(t_base_tcp_start) @ t_base_tcp
            dp, drot = acc[:3, 3], acc[:3, :3]
        for axis, v, lo, hi in zip("XYZ", dp, limits.lower_m, limits.upper_m, strict=True):
            if not lo <= v <= hi:
                return (
                    f"needs a correction of {v * 1e3:.0f} mm in {axis}, outside the POSCORR "
                    f"limits {lo * 1e3:.0f}..{hi * 1e3:.0f} mm ([rsi.poscorr])"
                )
        angle = rotation_angle_deg(drot)
        if angle > limits.max_rot_deg:
            return (
                f"needs a rotation of {angle:.1f} deg, more than the POSCORR MaxRotAngle "
                f"{limits.max_rot_deg:g} deg ([rsi.poscorr])"
            )
        return None

    return check


def check_workspace(
    viewpoints: Sequence[Viewpoint],
    t_base_hole: np.ndarray,
    t_tcp_cam: np.ndarray,
    checks: Sequence[TcpCheck],
    r_base_cam_start: np.ndarray | None = None,
) -> None:
    """GridError naming the first viewpoint a check refuses, and how many it refuses."""
    t_cam_tcp = invert(t_tcp_cam)
    first: tuple[Viewpoint, str] | None = None
    refused = 0
    for vp in viewpoints:
        t_base_tcp = camera_pose_at(vp, t_base_hole, r_base_cam_start) @ t_cam_tcp
        problem = next((p for p in (check(t_base_tcp) for check in checks) if p), None)
        if problem is not None:
            refused += 1
            first = first or (vp, problem)
    if first is not None:
        vp, problem = first
        raise GridError(
            f"outside the robot's workspace: viewpoint d = {vp.d_m:g} m, l = {vp.l_m:g} m, "
            f"theta = {vp.theta_deg:g} deg, phi = {vp.phi_deg:g} deg {problem} "
            f"({refused} of {len(viewpoints)} viewpoints refused)"
        )
