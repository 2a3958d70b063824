"""The analytic Jacobian against finite differences, its conditioning, and the paper's erratum."""

import numpy as np
import pytest

from fvs_rsi.config import TargetConfig
from fvs_rsi.control.features import FeaturePoints, desired_transform, error_vector
from fvs_rsi.control.jacobian import jacobian, newton_step
from fvs_rsi.pose import invert, make_transform, pose_to_matrix, rotvec_to_matrix

T_DES = desired_transform(TargetConfig())


def scene_moved(t_cam_hole: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The scene moved by the parameters x = [x y z b c] relative to the camera (jacobian.py)."""
    return make_transform(rotvec_to_matrix((x[4], x[3], 0.0)), x[:3]) @ t_cam_hole


def camera_moved(t_cam_hole: np.ndarray, step: tuple[float, ...]) -> np.ndarray:
    """T_cam'_hole after the camera moved by the step T_cam_cam' = [Rot((c, b, 0)), (x, y, z)]."""
    x, y, z, b, c = step
    return invert(make_transform(rotvec_to_matrix((c, b, 0.0)), (x, y, z))) @ t_cam_hole


def features(points: FeaturePoints, t_cam_hole: np.ndarray) -> np.ndarray:
    return np.array(error_vector(*points.points(t_cam_hole)))


def printed_jacobian(p1: tuple[float, ...], p2: tuple[float, ...]) -> np.ndarray:
    """The paper's J as printed: the c column is (−p_y, p_x, 0), the z-rotation derivative."""
    (p1x, p1y, p1z), (p2x, p2y, p2z) = p1, p2
    return np.array(
        [
            [1, 0, 0, p1z, -p1y],
            [1, 0, 0, p2z, -p2y],
            [0, 1, 0, 0, p1x],
            [0, 1, 0, 0, p2x],
            [0, 0, 1, -p1x, 0],
        ],
        dtype=float,
    )


def random_pose(rng: np.random.Generator) -> np.ndarray:
    return pose_to_matrix(
        *rng.uniform(-0.4, 0.4, 2), rng.uniform(0.3, 2.5), *rng.uniform(-60.0, 60.0, 3)
    )


def test_analytic_jacobian_matches_central_differences() -> None:
    rng = np.random.default_rng(42)
    h = 1e-6
    for _ in range(200):
        t_des = pose_to_matrix(
            *rng.uniform(-0.2, 0.2, 2), rng.uniform(0.3, 1.0), 0.0, *rng.uniform(-30.0, 30.0, 2)
        )
        points = FeaturePoints(t_des, rng.uniform(0.02, 0.5))
        t_cam_hole = random_pose(rng)
        numeric = np.empty((5, 5))
        for k in range(5):
            dx = np.zeros(5)
            dx[k] = h
            numeric[:, k] = (
                features(points, scene_moved(t_cam_hole, dx))
                - features(points, scene_moved(t_cam_hole, -dx))
            ) / (2 * h)
        analytic = jacobian(*points.points(t_cam_hole))
        assert np.linalg.norm(analytic - numeric) / np.linalg.norm(analytic) < 1e-6


def test_the_printed_column_is_the_z_rotation_derivative() -> None:
    # Moving the scene about the camera's z axis: its derivative is the printed c column.
    rng = np.random.default_rng(2)
    points = FeaturePoints(T_DES, 0.1)
    t_cam_hole = random_pose(rng)
    h = 1e-6

    def about_z(angle: float) -> np.ndarray:
        return features(
            points, make_transform(rotvec_to_matrix((0, 0, angle)), (0, 0, 0)) @ t_cam_hole
        )

    numeric = (about_z(h) - about_z(-h)) / (2 * h)
    printed = printed_jacobian(*points.points(t_cam_hole))[:, 4]
    assert numeric == pytest.approx(printed, abs=1e-8)


def test_closed_form_solve_equals_numpy_solve_and_det_is_axis_squared() -> None:
    rng = np.random.default_rng(9)
    for _ in range(200):
        points = FeaturePoints(T_DES, rng.uniform(0.02, 0.5))
        p1, p2 = points.points(random_pose(rng))
        e = error_vector(p1, p2)
        j = jacobian(p1, p2)
        assert np.array(newton_step(p1, p2, e)) == pytest.approx(
            np.linalg.solve(j, e), rel=1e-10, abs=1e-12
        )
        assert abs(np.linalg.det(j)) == pytest.approx((p2[2] - p1[2]) ** 2, rel=1e-9)


def test_jacobian_is_well_conditioned_at_and_near_the_goal_and_the_printed_one_singular() -> None:
    points = FeaturePoints(T_DES, 0.1)
    p1, p2 = points.points(T_DES)
    # cond ≈ 2/L at the goal (metres against radians): 20 for L = 0.1 m.
    assert np.linalg.cond(jacobian(p1, p2)) < 21.0
    printed = printed_jacobian(p1, p2)
    assert np.linalg.matrix_rank(printed) == 4  # c column zero, rows p1y and p2y equal
    assert not printed[:, 4].any()
    assert np.array_equal(printed[2], printed[3])
    rng = np.random.default_rng(4)
    for _ in range(200):
        offset = np.concatenate((rng.uniform(-0.02, 0.02, 3), np.radians(rng.uniform(-2, 2, 2))))
        near = points.points(scene_moved(T_DES, offset))
        assert np.linalg.cond(jacobian(*near)) < 25.0
        assert np.linalg.cond(printed_jacobian(*near)) > 1e2


def test_one_newton_step_lands_on_the_goal_to_second_order() -> None:
    rng = np.random.default_rng(8)
    points = FeaturePoints(T_DES, 0.1)
    for _ in range(50):
        direction = rng.normal(size=6)  # includes a turn about the optical axis (not controlled)
        direction /= np.linalg.norm(direction)
        residuals = []
        for eps in (1e-2, 1e-3):
            t_cam_hole = (
                make_transform(rotvec_to_matrix(eps * direction[3:]), eps * direction[:3]) @ T_DES
            )
            p1, p2 = points.points(t_cam_hole)
            e0 = np.linalg.norm(error_vector(p1, p2))
            after = camera_moved(t_cam_hole, newton_step(p1, p2, error_vector(p1, p2)))
            residuals.append(np.linalg.norm(features(points, after)))
            assert residuals[-1] < 10.0 * e0**2 + 1e-15
        # Second order: ten times closer, a hundred times smaller.
        assert residuals[0] / residuals[1] == pytest.approx(100.0, rel=0.2)
