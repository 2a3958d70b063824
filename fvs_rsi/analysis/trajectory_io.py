"""A servo run as plain per-cycle arrays, and its trajectory.csv.

Filled alike by ``fvs-rsi simulate`` (the ideal loop) and ``fvs-rsi demo`` (the emulator run):
each gives per cycle the time, the error e it servoed on, the hole pose in the camera frame and
the camera's step; ``Trajectory.from_poses`` derives the rest. When only poses are at hand,
``camera_steps`` recovers each cycle's step from consecutive poses.

trajectory.csv, one row per cycle (lengths in m unless marked, angles in deg):
    t_s, e1_m .. e5_m                  the features e = (p1x, p2x, p1y, p2y, p1z)
    x_m y_m z_m a_deg b_deg c_deg      T_cam_hole, KUKA X Y Z A B C (the paper's figures)
    step_x_mm step_y_mm step_z_mm      the camera's step this cycle, in its own frame
    step_rx_deg step_ry_deg step_rz_deg   (rotation vector)
    position_error_mm axis_error_deg   against the goal (run_metrics.py)
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fvs_rsi.analysis.run_metrics import pose_errors
from fvs_rsi.pose import invert, matrix_to_pose, matrix_to_rotvec

COLUMNS: tuple[str, ...] = (
    "t_s",
    *(f"e{k}_m" for k in range(1, 6)),
    "x_m",
    "y_m",
    "z_m",
    "a_deg",
    "b_deg",
    "c_deg",
    "step_x_mm",
    "step_y_mm",
    "step_z_mm",
    "step_rx_deg",
    "step_ry_deg",
    "step_rz_deg",
    "position_error_mm",
    "axis_error_deg",
)


@dataclass(frozen=True)
class Trajectory:
    """One row per cycle; NaN where a cycle had no value (e.g. no error without a pose)."""

    t_s: np.ndarray  # (N,)
    error_m: np.ndarray  # (N, 5)
    hole_pose: np.ndarray  # (N, 6): T_cam_hole as x y z m, a b c deg
    step: np.ndarray  # (N, 6): camera step, x y z mm and rotation vector deg (camera frame)
    position_error_mm: np.ndarray  # (N,)
    axis_error_deg: np.ndarray  # (N,)

    @classmethod
    def from_poses(
        cls,
        t_s: Sequence[float] | np.ndarray,
        t_cam_holes: Sequence[np.ndarray],
        errors_m: Sequence[Sequence[float]] | np.ndarray,
        steps: Sequence[Sequence[float]] | np.ndarray,
        t_des: np.ndarray,
    ) -> Trajectory:
        """From the per-cycle T_cam_hole (4x4), e (5) and step (6, as in ``step``)."""
        goal = np.array([pose_errors(t, t_des) for t in t_cam_holes]).reshape(-1, 2)
        return cls(
            t_s=np.asarray(t_s, dtype=float),
            error_m=np.asarray(errors_m, dtype=float).reshape(-1, 5),
            hole_pose=np.array([matrix_to_pose(t) for t in t_cam_holes]).reshape(-1, 6),
            step=np.asarray(steps, dtype=float).reshape(-1, 6),
            position_error_mm=goal[:, 0],
            axis_error_deg=goal[:, 1],
        )

    @property
    def step_mm(self) -> np.ndarray:
        return np.linalg.norm(self.step[:, :3], axis=1)

    @property
    def step_deg(self) -> np.ndarray:
        return np.linalg.norm(self.step[:, 3:], axis=1)


def camera_steps(t_cam_holes: Sequence[np.ndarray]) -> np.ndarray:
    """(N, 6): how the camera moved from each sample to the next (the hole is fixed, so
    T_cam_cam' = T_cam_hole · T_cam'_hole⁻¹), x y z mm and rotation vector deg; zero after the
    last sample."""
    steps = np.zeros((len(t_cam_holes), 6))
    for k in range(len(t_cam_holes) - 1):
        motion = t_cam_holes[k] @ invert(t_cam_holes[k + 1])
        steps[k, :3] = motion[:3, 3] * 1e3
        steps[k, 3:] = np.degrees(matrix_to_rotvec(motion[:3, :3]))
    return steps


def write_trajectory_csv(path: Path, trajectory: Trajectory) -> None:
    table = np.column_stack(
        (
            trajectory.t_s,
            trajectory.error_m,
            trajectory.hole_pose,
            trajectory.step,
            trajectory.position_error_mm,
            trajectory.axis_error_deg,
        )
    )
    # 10 significant digits: sub-micrometre near the goal, half the size of repr floats.
    np.savetxt(path, table, fmt="%.10g", delimiter=",", header=",".join(COLUMNS), comments="")


def read_trajectory_csv(path: Path) -> Trajectory:
    """Read a trajectory.csv back (ValueError naming the file if it is not one)."""
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows or tuple(rows[0]) != COLUMNS:
        raise ValueError(f"{path}: not a trajectory.csv (header differs)")
    try:
        table = np.array([[float(v) for v in row] for row in rows[1:]]).reshape(-1, len(COLUMNS))
    except ValueError as exc:
        raise ValueError(f"{path}: bad value: {exc}") from None
    return Trajectory(
        t_s=table[:, 0],
        error_m=table[:, 1:6],
        hole_pose=table[:, 6:12],
        step=table[:, 12:18],
        position_error_mm=table[:, 18],
        axis_error_deg=table[:, 19],
    )
