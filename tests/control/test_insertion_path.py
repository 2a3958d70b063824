"""The tip's trapezoidal path along the hole axis, and the tool/hole geometry (issue #16)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fvs_rsi.config import ControlConfig, TargetConfig
from fvs_rsi.control.insertion_geometry import servo_goal, tip_in_hole
from fvs_rsi.control.insertion_path import AxisPath
from fvs_rsi.control.servo import FeatureServo
from fvs_rsi.pose import pose_to_matrix, rot_z_deg

TAU = 0.004


def test_the_path_arrives_at_rest_within_speed_and_acceleration() -> None:
    path = AxisPath(0.02, 0.25, TAU)
    v_prev, n = 0.0, 0
    while not path.at(0.65):
        ds = path.advance(0.65, go=True)
        v = ds / TAU
        assert abs(v) <= 0.02 + 1e-12
        assert abs(v - v_prev) <= 0.25 * TAU + 1e-12 or path.at(0.65)
        v_prev, n = v, n + 1
    assert path.s == 0.65 and n * TAU == pytest.approx(0.65 / 0.02 + 0.02 / 0.25, rel=0.01)
    while not path.at(0.0):  # and back
        path.advance(0.0, go=True)
    assert path.s == 0.0


def test_a_doubtful_cycle_brakes_the_path_at_its_acceleration() -> None:
    path = AxisPath(0.02, 0.25, TAU)
    for _ in range(100):
        path.advance(0.65, go=True)
    assert path.v == pytest.approx(0.02)
    path.advance(0.65, go=False)
    assert path.v == pytest.approx(0.02 - 0.25 * TAU)
    for _ in range(30):
        path.advance(0.65, go=False)
    assert path.v == 0.0 and path.s < 0.65


def test_tip_in_hole_measures_lateral_axis_and_depth() -> None:
    tool = pose_to_matrix(0.0, 0.15, 0.0, 0.0, 0.0, 0.0)
    hole = pose_to_matrix(0.003, 0.154, 0.6, 17.0, 0.0, 0.0)  # twist does not matter
    lateral_m, axis_deg, depth_m = tip_in_hole(hole, tool)
    assert lateral_m == pytest.approx(0.005) and axis_deg == pytest.approx(0.0, abs=1e-6)
    assert depth_m == pytest.approx(-0.6)
    tilted = pose_to_matrix(0.0, 0.15, 0.6, 0.0, 0.4, 0.0)
    assert tip_in_hole(tilted, tool)[1] == pytest.approx(0.4)


def test_the_servo_goal_removes_only_the_twist_and_shifts_along_the_axis() -> None:
    hole = pose_to_matrix(0.01, 0.15, 0.6, 0.0, 5.0, -3.0) @ np.block(
        [[rot_z_deg(25.0), np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]]
    )
    out = servo_goal(hole, np.eye(3), 0.0)
    assert np.allclose(out[:3, 3], hole[:3, 3]) and np.allclose(out[:3, 2], hole[:3, 2])
    m = out[:3, :3]
    assert math.atan2(m[1, 0] - m[0, 1], m[0, 0] + m[1, 1]) == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(servo_goal(hole, np.eye(3), 0.1)[:3, 3], hole[:3, 3] + 0.1 * hole[:3, 2])
    assert np.allclose(servo_goal(hole, np.eye(3), 0.1)[:3, :3], out[:3, :3])


def test_untwisted_the_servo_puts_the_hole_on_the_tools_axis() -> None:
    """The paper's e = 0 leaves the rotation about the optical axis free: a hole at the target
    but turned 2° about the optical axis is 5 mm off the tool's axis, yet e = 0. Untwisted,
    the servo sees an error there and none where the hole is on the tool's axis."""
    servo = FeatureServo(ControlConfig(), TargetConfig())
    target = pose_to_matrix(0.0, 0.15, 0.6, 0.0, 0.0, 0.0)
    turned = pose_to_matrix(0.0, 0.0, 0.0, 2.0, 0.0, 0.0) @ target
    assert max(map(abs, servo.step(turned).error)) < 1e-12
    assert max(map(abs, servo.step(servo_goal(turned, np.eye(3), 0.0)).error)) > 1e-3
    on_axis = pose_to_matrix(0.0, 0.15, 0.6, 30.0, 0.0, 0.0)
    assert max(map(abs, servo.step(servo_goal(on_axis, np.eye(3), 0.0)).error)) < 1e-12
