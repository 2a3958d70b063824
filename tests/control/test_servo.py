import math

import numpy as np
import pytest

from fvs_rsi.config import ControlConfig, TargetConfig
from fvs_rsi.control.features import desired_transform
from fvs_rsi.control.servo import FeatureServo
from fvs_rsi.pose import (
    invert,
    make_transform,
    pose_to_matrix,
    rot_y_deg,
    rot_z_deg,
    rotvec_to_matrix,
)

PAPER_START = pose_to_matrix(0.11, 0.005, 0.9, 0.0, 8.0, 27.0)
T_DES = desired_transform(TargetConfig())


def moved(t_cam_hole: np.ndarray, dp_m: np.ndarray, drot_rad: np.ndarray) -> np.ndarray:
    return invert(make_transform(rotvec_to_matrix(drot_rad), dp_m)) @ t_cam_hole


def test_at_the_goal_the_step_is_zero() -> None:
    servo = FeatureServo(ControlConfig(), TargetConfig())
    for t_cam_hole in (T_DES, make_transform(rot_z_deg(30.0), (0, 0, 0)) @ T_DES):
        step = servo.step(t_cam_hole)
        assert step.ok
        assert np.abs(step.error).max() < 1e-15
        assert np.abs(step.dp_m).max() < 1e-15
        assert np.abs(step.drot_rad).max() < 1e-15


def test_paper_start_steps_at_the_translation_cap_and_below_the_rotation_cap() -> None:
    servo = FeatureServo(ControlConfig(), TargetConfig())
    step = servo.step(PAPER_START)
    assert step.ok and step.newton is not None
    assert np.linalg.norm(step.dp_m) == pytest.approx(0.05 * 0.004, rel=1e-12)  # 0.2 mm
    x, y, z, b, c = step.newton
    assert step.dp_m / np.linalg.norm(step.dp_m) == pytest.approx(
        np.array([x, y, z]) / math.hypot(x, y, z)
    )
    # The rotation is β'_r times Newton's (≈ 0.03°), far below 0.16°; none about the optical axis.
    assert step.drot_rad == pytest.approx([0.001 * c, 0.001 * b, 0.0], rel=1e-12)
    assert math.degrees(np.linalg.norm(step.drot_rad)) < 0.16


def test_closed_loop_converges_with_a_large_gain() -> None:
    servo = FeatureServo(
        ControlConfig(beta_p=0.2, beta_r=0.2, v_max=2.0, w_max=360.0), TargetConfig()
    )
    t_cam_hole = pose_to_matrix(0.05, 0.1, 0.7, 10.0, 5.0, -8.0)
    for _ in range(300):
        step = servo.step(t_cam_hole)
        t_cam_hole = moved(t_cam_hole, step.dp_m, step.drot_rad)
    assert np.abs(servo.step(t_cam_hole).error).max() < 1e-12


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_pose_gives_no_step(bad: float) -> None:
    servo = FeatureServo(ControlConfig(), TargetConfig())
    for row, col in ((0, 0), (2, 1), (1, 3)):
        t = PAPER_START.copy()
        t[row, col] = bad
        step = servo.step(t)
        assert not step.ok and step.dp_m is None and step.drot_rad is None
        assert "not finite" in step.problem


def test_hole_seen_edge_on_or_from_behind_gives_no_step() -> None:
    servo = FeatureServo(ControlConfig(), TargetConfig())
    for tilt_deg in (85.0, 120.0, 180.0):
        step = servo.step(make_transform(rot_y_deg(tilt_deg), (0, 0, 0)) @ T_DES)
        assert not step.ok and step.dp_m is None
        assert f"{tilt_deg:.0f} deg off the optical axis" in step.problem
    assert servo.step(make_transform(rot_y_deg(75.0), (0, 0, 0)) @ T_DES).ok


def test_a_missing_step_restarts_the_acceleration_ramp() -> None:
    servo = FeatureServo(ControlConfig(a_max=0.5), TargetConfig())
    first = np.linalg.norm(servo.step(PAPER_START).dp_m)
    assert first == pytest.approx(0.5 * 0.004**2)
    servo.step(PAPER_START)
    bad = PAPER_START.copy()
    bad[0, 3] = math.nan
    servo.step(bad)
    assert np.linalg.norm(servo.step(PAPER_START).dp_m) == pytest.approx(first)
    servo.step(PAPER_START)
    servo.reset()
    assert np.linalg.norm(servo.step(PAPER_START).dp_m) == pytest.approx(first)
