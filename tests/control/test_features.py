import numpy as np
import pytest

from fvs_rsi.config import TargetConfig
from fvs_rsi.control.features import FeaturePoints, desired_transform, error_vector
from fvs_rsi.pose import invert, make_transform, pose_to_matrix, rot_y_deg, rot_z_deg

T_DES = desired_transform(TargetConfig())


def test_desired_transform_is_the_target_pose() -> None:
    t = desired_transform(TargetConfig(x=0.01, y=0.15, z=0.6, b=5.0, c=-3.0))
    assert np.array_equal(t, pose_to_matrix(0.01, 0.15, 0.6, 0.0, 5.0, -3.0))


def test_points_are_d_origin_and_axis_in_the_camera_frame() -> None:
    rng = np.random.default_rng(1)
    points = FeaturePoints(T_DES, 0.1)
    for _ in range(50):
        t_cam_hole = pose_to_matrix(
            *rng.uniform(-0.3, 0.3, 2), rng.uniform(0.3, 2.0), *rng.uniform(-60.0, 60.0, 3)
        )
        t_cam_d = t_cam_hole @ invert(T_DES)
        p1, p2 = points.points(t_cam_hole)
        assert p1 == pytest.approx(t_cam_d[:3, 3], abs=1e-15)
        assert p2 == pytest.approx(t_cam_d[:3, 3] + 0.1 * t_cam_d[:3, 2], abs=1e-15)
        assert error_vector(p1, p2) == (p1[0], p2[0], p1[1], p2[1], p1[2])


def test_error_is_zero_at_the_goal_and_for_any_turn_about_the_optical_axis() -> None:
    points = FeaturePoints(T_DES, 0.1)
    for a_deg in (0.0, 25.0, -170.0):
        # The camera turned about its own optical axis sees the hole at Rz·T_des.
        t_cam_hole = make_transform(rot_z_deg(a_deg), (0, 0, 0)) @ T_DES
        p1, p2 = points.points(t_cam_hole)
        assert np.abs(error_vector(p1, p2)).max() < 1e-15
        assert p2 == pytest.approx((0.0, 0.0, 0.1), abs=1e-15)


def test_error_cannot_tell_the_goal_from_its_mirror_image() -> None:
    # The camera at D but looking backwards (turned 180° about its y axis): e = 0 too, with
    # p2 behind the camera. The servo has to refuse that (tests/control/test_servo.py).
    points = FeaturePoints(T_DES, 0.1)
    p1, p2 = points.points(make_transform(rot_y_deg(180.0), (0, 0, 0)) @ T_DES)
    assert np.abs(error_vector(p1, p2)).max() < 1e-15
    assert p2[2] == pytest.approx(-0.1)
