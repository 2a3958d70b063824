"""Hand–eye calibration from a fixed hole: the camera mount and the hole, solved together (pure).

Every observation i is a robot pose T_base_tcp_i (RIst) and what the camera saw from it: the
hole's centre p_i and axis u_i in the camera frame. A round hole fixes no rotation about its own
axis, so nothing else is used. The hole does not move, so with the mount M = T_tcp_cam

    c = R_i·(R_M·p_i + t_M) + q_i        n = R_i·R_M·u_i            for every i,

with c (centre) and n (unit axis) the hole in BASE. The unknowns: M (6 DOF), c (3), n (2: a
direction) — 11 parameters, solved by robust nonlinear least squares (``scipy.optimize.
least_squares``, soft-L1 loss: a wild detection counts linearly, not squared) over all
observations' 3 + 3 residuals.

Units inside the solver are chosen so that the Jacobian's columns are comparable: translations
in mm, rotations in mrad (1 mrad at the working distance of 0.6 m moves a point 0.6 mm);
residuals are divided by their expected noise (``sigma_point_mm``, ``sigma_axis_deg``), so a
residual of 1 is one standard deviation of the camera's measurement.

Observability: the singular values of that scaled Jacobian at the solution. One near zero
means some combination of parameters does not change any residual: the poses do not pin it
down (all poses with one orientation, say, leave the mount's translation and the hole's centre
trading off). The result is refused (``observable = False``) when the smallest singular value
is below ``MAX_CONDITION``⁻¹ of the largest.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import least_squares

from fvs_rsi.errors import FvsRsiError
from fvs_rsi.pose import make_transform, rotvec_to_matrix

# Above this ratio of the largest to the smallest singular value of the scaled Jacobian a
# direction of the 11 parameters is not determined by the poses: noise of one σ would move it
# by more than MAX_CONDITION / s_max σ. Well spread pose sets give 10–100 (see the tests).
MAX_CONDITION = 1.0e3
N_PARAMS = 11
MOUNT_PARAMS = slice(0, 6)
MIN_OBSERVATIONS = 3
OUTLIER_SIGMAS = 5.0  # a residual beyond this many σ of the measurement is a wild detection


@dataclass(frozen=True)
class Observation:
    """One view of the hole: the robot's TCP in BASE (m) and the detected hole in the camera."""

    t_base_tcp: np.ndarray  # 4x4, metres
    centre_cam_m: np.ndarray  # (3,), the hole's centre in the camera frame
    axis_cam: np.ndarray  # (3,), unit: the hole's axis in the camera frame (into the wall)


@dataclass(frozen=True)
class Calibration:
    t_tcp_cam: np.ndarray  # 4x4: the mount, metres
    hole_centre_base_m: np.ndarray  # (3,)
    hole_axis_base: np.ndarray  # (3,), unit
    point_residuals_mm: np.ndarray  # (n,): |R_i·(R_M·p_i + t_M) + q_i − c|
    axis_residuals_deg: np.ndarray  # (n,): angle between R_i·R_M·u_i and n
    singular_values: np.ndarray  # (11,), of the scaled Jacobian, descending
    condition: float  # s_max / s_min (inf when s_min = 0)
    observable: bool  # condition <= MAX_CONDITION
    unobservable_mount_direction: np.ndarray | None  # the mount's share of the weakest direction
    outliers: int = 0  # observations left out of the second pass

    @property
    def rms_point_mm(self) -> float:
        return float(np.sqrt(np.mean(self.point_residuals_mm**2)))

    @property
    def rms_axis_deg(self) -> float:
        return float(np.sqrt(np.mean(self.axis_residuals_deg**2)))


class CalibrationInputError(FvsRsiError, ValueError):
    """The observations cannot be solved at all (too few, not finite, not unit axes)."""


def solve_mount(
    observations: Sequence[Observation],
    t_tcp_cam_guess: np.ndarray,
    sigma_point_mm: float = 1.0,
    sigma_axis_deg: float = 0.5,
) -> Calibration:
    """The mount and the hole in BASE that best explain ``observations``, starting from the
    mount the service believes (``t_tcp_cam_guess``).

    Two passes: the robust fit over all observations, then again without those whose residual
    exceeds ``OUTLIER_SIGMAS`` standard deviations of the measurement (soft-L1 bounds a wild
    detection's pull, but does not remove it). The residuals reported cover all observations."""
    first = _solve(observations, t_tcp_cam_guess, sigma_point_mm, sigma_axis_deg)
    keep = (first.point_residuals_mm <= OUTLIER_SIGMAS * sigma_point_mm) & (
        first.axis_residuals_deg <= OUTLIER_SIGMAS * sigma_axis_deg
    )
    if keep.all() or keep.sum() < MIN_OBSERVATIONS:
        return first
    inliers = [o for o, k in zip(observations, keep, strict=True) if k]
    second = _solve(inliers, first.t_tcp_cam, sigma_point_mm, sigma_axis_deg)
    point_mm, axis_deg = _residuals(
        _stack(observations),
        second.t_tcp_cam,
        second.hole_centre_base_m * 1e3,
        second.hole_axis_base,
    )
    return replace(
        second,
        point_residuals_mm=point_mm,
        axis_residuals_deg=axis_deg,
        outliers=int((~keep).sum()),
    )


def _solve(
    observations: Sequence[Observation],
    t_tcp_cam_guess: np.ndarray,
    sigma_point_mm: float,
    sigma_axis_deg: float,
) -> Calibration:
    rot, trans, centre, axis = _stack(observations)
    r0, t0_mm = t_tcp_cam_guess[:3, :3], t_tcp_cam_guess[:3, 3] * 1e3
    # The hole as the guessed mount puts it, seen from the first pose: the starting point.
    cam0 = rot[0] @ r0
    c0_mm = cam0 @ centre[0] + rot[0] @ t0_mm + trans[0]
    n0 = cam0 @ axis[0]
    e1, e2 = _tangent_basis(n0)
    sigma_axis_mrad = math.radians(sigma_axis_deg) * 1e3

    def unpack(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        r_m = r0 @ rotvec_to_matrix(theta[0:3] * 1e-3)
        t_m = t0_mm + theta[3:6]
        c = c0_mm + theta[6:9]
        n = n0 + 1e-3 * (theta[9] * e1 + theta[10] * e2)
        return r_m, t_m, c, n / np.linalg.norm(n)

    def residuals(theta: np.ndarray) -> np.ndarray:
        r_m, t_m, c, n = unpack(theta)
        r_base_cam = rot @ r_m  # (k,3,3)
        point = np.einsum("kij,kj->ki", r_base_cam, centre) + rot @ t_m + trans - c
        ray = np.einsum("kij,kj->ki", r_base_cam, axis) - n  # ≈ angle in rad, both unit
        return np.concatenate(
            [(point / sigma_point_mm).ravel(), (ray * 1e3 / sigma_axis_mrad).ravel()]
        )

    fit = least_squares(
        residuals, np.zeros(N_PARAMS), loss="soft_l1", f_scale=3.0, x_scale=1.0, method="trf"
    )
    r_m, t_m, c, n = unpack(fit.x)
    t_tcp_cam = make_transform(r_m, t_m * 1e-3)
    point_mm, axis_deg = _residuals((rot, trans, centre, axis), t_tcp_cam, c, n)
    # The Jacobian of the plain (unrobust) residuals: whether the poses determine the parameters
    # is a property of the geometry, not of how outliers are down-weighted.
    jac = _numeric_jacobian(residuals, fit.x)
    _, sv, vt = np.linalg.svd(jac, full_matrices=False)
    condition = float(sv[0] / sv[-1]) if sv[-1] > 0.0 else math.inf
    observable = condition <= MAX_CONDITION
    weakest = None if observable else vt[-1, MOUNT_PARAMS]
    return Calibration(
        t_tcp_cam=t_tcp_cam,
        hole_centre_base_m=c * 1e-3,
        hole_axis_base=n,
        point_residuals_mm=point_mm,
        axis_residuals_deg=axis_deg,
        singular_values=sv,
        condition=condition,
        observable=observable,
        unobservable_mount_direction=weakest,
    )


def _residuals(
    stacked: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    t_tcp_cam: np.ndarray,
    centre_mm: np.ndarray,
    axis_base: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Per observation: the distance (mm) of its centre from the hole's and the angle (deg)
    of its axis from the hole's, both in BASE through the mount ``t_tcp_cam``."""
    rot, trans, centre, axis = stacked
    r_base_cam = rot @ t_tcp_cam[:3, :3]
    point = np.einsum("kij,kj->ki", r_base_cam, centre) + rot @ (t_tcp_cam[:3, 3] * 1e3)
    point += trans - centre_mm
    seen = np.einsum("kij,kj->ki", r_base_cam, axis)
    cross = np.linalg.norm(np.cross(seen, axis_base), axis=1)
    return np.linalg.norm(point, axis=1), np.degrees(np.arctan2(cross, seen @ axis_base))


def describe_direction(direction: np.ndarray) -> str:
    """The mount's share of a weak parameter direction, in words (for the refusal message)."""
    names = (
        "rotation about camera x",
        "rotation about camera y",
        "rotation about camera z",
        "translation along TCP x",
        "translation along TCP y",
        "translation along TCP z",
    )
    order = np.argsort(-np.abs(direction))
    parts = [names[i] for i in order[:2] if abs(direction[i]) > 0.2]
    return " and ".join(parts) if parts else "the hole's pose (not the mount)"


def _stack(
    observations: Sequence[Observation],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rotations (k,3,3), TCP positions in mm (k,3), centres in mm (k,3), unit axes (k,3)."""
    if len(observations) < MIN_OBSERVATIONS:
        raise CalibrationInputError(
            f"need at least {MIN_OBSERVATIONS} observations (got {len(observations)})"
        )
    rot = np.array([o.t_base_tcp[:3, :3] for o in observations], dtype=float)
    trans = np.array([o.t_base_tcp[:3, 3] for o in observations], dtype=float) * 1e3
    centre = np.array([o.centre_cam_m for o in observations], dtype=float) * 1e3
    axis = np.array([o.axis_cam for o in observations], dtype=float)
    if not all(np.isfinite(a).all() for a in (rot, trans, centre, axis)):
        raise CalibrationInputError("an observation is not finite")
    if np.abs(np.linalg.norm(axis, axis=1) - 1.0).max() > 1e-6:
        raise CalibrationInputError("an observed axis is not a unit vector")
    return rot, trans, centre, axis


def _tangent_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to the unit ``n`` and to each other."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def _numeric_jacobian(
    f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, step: float = 1e-4
) -> np.ndarray:
    """Central differences (the parameters are in mm and mrad: 1e-4 is tiny against them)."""
    cols = []
    for j in range(x.size):
        dx = np.zeros_like(x)
        dx[j] = step
        cols.append((f(x + dx) - f(x - dx)) / (2.0 * step))
    return np.column_stack(cols)
