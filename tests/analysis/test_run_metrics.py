import math

import numpy as np
import pytest

from fvs_rsi.analysis.run_metrics import convergence_summary, pose_errors, settling_time_s
from fvs_rsi.config import TargetConfig
from fvs_rsi.control.features import desired_transform
from fvs_rsi.pose import make_transform, rot_y_deg, rot_z_deg

T_DES = desired_transform(TargetConfig())


def camera_moved(rot: np.ndarray, trans: tuple[float, float, float]) -> np.ndarray:
    """T_cam_hole seen after the camera, sitting at the goal, moved by [rot, trans]."""
    return np.linalg.inv(make_transform(rot, trans)) @ T_DES


def test_pose_errors_against_the_goal() -> None:
    assert pose_errors(T_DES, T_DES) == pytest.approx((0.0, 0.0), abs=1e-12)
    # A turn about the optical axis is not an error.
    assert pose_errors(camera_moved(rot_z_deg(30.0), (0, 0, 0)), T_DES) == pytest.approx(
        (0.0, 0.0), abs=1e-12
    )
    assert pose_errors(camera_moved(np.eye(3), (0.006, 0.0, -0.008)), T_DES) == pytest.approx(
        (10.0, 0.0), abs=1e-9
    )
    assert pose_errors(camera_moved(rot_y_deg(2.0), (0, 0, 0)), T_DES) == pytest.approx(
        (0.0, 2.0), abs=1e-9
    )


def test_settling_time_is_the_last_entry_into_the_bounds() -> None:
    t = np.arange(6) * 0.5
    pos = np.array([20.0, 5.0, 12.0, 8.0, 3.0, 2.0])  # in, out again, then in for good
    axis = np.array([0.5, 0.5, 0.5, 0.5, 0.5, 0.5])
    assert settling_time_s(t, pos, axis, 10.0, 1.0) == 1.5
    assert settling_time_s(t, pos, axis, 10.0, 0.1) is None  # the axis never gets there
    assert settling_time_s(t, np.full(6, 1.0), axis, 10.0, 1.0) == 0.0
    pos_nan = pos.copy()
    pos_nan[4] = math.nan
    assert settling_time_s(t, pos_nan, axis, 10.0, 1.0) == 2.5
    assert settling_time_s(t[:0], pos[:0], axis[:0], 10.0, 1.0) is None


def test_convergence_summary() -> None:
    t = np.arange(5) * 1.0
    s = convergence_summary(
        t,
        np.array([50.0, 9.0, 0.9, 0.5, 0.4]),
        np.array([5.0, 0.9, 0.2, 0.09, 0.05]),
        np.array([0.2, 0.2, math.nan, 0.1, 0.0]),
        np.array([0.1, 0.05, 0.0, 0.0, 0.0]),
    )
    assert s == {
        "time_to_10mm_1deg_s": 1.0,
        "time_to_1mm_0p1deg_s": 3.0,
        "converged": True,
        "final_position_error_mm": 0.4,
        "final_axis_error_deg": 0.05,
        "max_step_mm": 0.2,
        "max_step_deg": 0.1,
    }
    far = convergence_summary(t, np.full(5, 50.0), np.full(5, 5.0), np.zeros(5), np.zeros(5))
    assert far["converged"] is False
    assert far["time_to_10mm_1deg_s"] is None and far["time_to_1mm_0p1deg_s"] is None
