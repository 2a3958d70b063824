"""KUKA pose math against scipy's rotations, with gimbal lock and the rotation-vector edges."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from fvs_rsi.pose import (
    abc_to_matrix,
    angle_between_deg,
    interpolate,
    invert,
    make_transform,
    matrix_to_abc,
    matrix_to_pose,
    matrix_to_rotvec,
    pose_to_matrix,
    rot_x_deg,
    rot_y_deg,
    rot_z_deg,
    rotation_angle_deg,
    rotvec_to_matrix,
)

angles = st.floats(-180.0, 180.0, allow_nan=False)
b_angles = st.floats(-90.0, 90.0, allow_nan=False)
# B at and within a hair of gimbal lock, where the matrix -> ABC -> matrix round trip is hardest.
NEAR_GIMBAL_B = [
    sign * (90.0 - d) for sign in (1.0, -1.0) for d in (0.0, 1e-14, 1e-12, 1e-9, 1e-7, 1e-5, 1e-3)
]


def scipy_matrix(a: float, b: float, c: float) -> np.ndarray:
    return Rotation.from_euler("ZYX", [a, b, c], degrees=True).as_matrix()


@given(angles, b_angles, angles)
@settings(max_examples=300, deadline=None)
def test_abc_to_matrix_is_scipy_zyx(a: float, b: float, c: float) -> None:
    assert np.abs(abc_to_matrix(a, b, c) - scipy_matrix(a, b, c)).max() < 1e-15 * 8
    composed = rot_z_deg(a) @ rot_y_deg(b) @ rot_x_deg(c)
    assert np.abs(abc_to_matrix(a, b, c) - composed).max() < 1e-15 * 8


@given(angles, b_angles, angles)
@settings(max_examples=300, deadline=None)
def test_matrix_round_trip_through_abc(a: float, b: float, c: float) -> None:
    rot = scipy_matrix(a, b, c)
    assert np.abs(abc_to_matrix(*matrix_to_abc(rot)) - rot).max() < 2e-15


@pytest.mark.parametrize("b", NEAR_GIMBAL_B)
def test_matrix_round_trip_at_and_near_gimbal_lock(b: float) -> None:
    rng = np.random.default_rng(7)
    for a, c in rng.uniform(-180.0, 180.0, size=(200, 2)):
        rot = scipy_matrix(a, b, c)
        a2, b2, c2 = matrix_to_abc(rot)
        assert -90.0 <= b2 <= 90.0
        assert np.abs(abc_to_matrix(a2, b2, c2) - rot).max() < 2e-15


def test_angles_come_back_where_they_are_unique() -> None:
    assert matrix_to_abc(abc_to_matrix(30.0, -40.0, 170.0)) == pytest.approx((30.0, -40.0, 170.0))
    # Gimbal lock: only A ∓ C is defined; A takes it and C is 0.
    a, b, c = matrix_to_abc(abc_to_matrix(30.0, 90.0, 10.0))
    assert (a, b, c) == pytest.approx((20.0, 90.0, 0.0), abs=1e-12)
    a, b, c = matrix_to_abc(abc_to_matrix(30.0, -90.0, 10.0))
    assert (a, b, c) == pytest.approx((40.0, -90.0, 0.0), abs=1e-12)


def test_pose_round_trip_and_invert() -> None:
    rng = np.random.default_rng(3)
    for _ in range(100):
        xyz = rng.uniform(-2.0, 2.0, 3)
        abc = (
            rng.uniform(-180, 180),
            rng.choice([rng.uniform(-90, 90), 90.0, -90.0]),
            rng.uniform(-180, 180),
        )
        t = pose_to_matrix(*xyz, *abc)
        assert np.abs(pose_to_matrix(*matrix_to_pose(t)) - t).max() < 1e-14
        assert np.abs(invert(t) @ t - np.eye(4)).max() < 1e-14
        assert np.abs(invert(t) - np.linalg.inv(t)).max() < 1e-13


def test_transform_maps_frame_b_into_frame_a() -> None:
    t_a_b = make_transform(rot_z_deg(90.0), (1.0, 0.0, 0.0))
    # b's x axis is a's y axis; b's origin sits at a's (1, 0, 0).
    assert t_a_b @ np.array([1.0, 0.0, 0.0, 1.0]) == pytest.approx([1.0, 1.0, 0.0, 1.0])


@pytest.mark.parametrize("theta", [0.0, 1e-300, 1e-12, 1e-8, 1e-3, 0.5, 2.0, math.pi - 1e-3])
def test_rotvec_to_matrix_is_scipy(theta: float) -> None:
    rng = np.random.default_rng(11)
    for _ in range(50):
        k = rng.normal(size=3)
        w = theta * k / np.linalg.norm(k)
        assert np.abs(rotvec_to_matrix(w) - Rotation.from_rotvec(w).as_matrix()).max() < 1e-15 * 4


@pytest.mark.parametrize(
    "theta",
    [1e-12, 1e-8, 1e-5, 0.3, 1.5, 1.6, 3.0, math.pi - 1e-3, math.pi - 1e-6, math.pi - 1e-9],
)
def test_matrix_to_rotvec_recovers_the_vector(theta: float) -> None:
    rng = np.random.default_rng(5)
    for _ in range(100):
        k = rng.normal(size=3)
        w = theta * k / np.linalg.norm(k)
        rot = Rotation.from_rotvec(w).as_matrix()
        back = matrix_to_rotvec(rot)
        # Absolute accuracy at rounding level at every angle, relative for the small ones.
        assert np.abs(back - w).max() < max(4e-16, 1e-15 * theta)
        assert rotation_angle_deg(rot) == pytest.approx(math.degrees(theta), rel=1e-12)


def test_matrix_to_rotvec_at_exactly_pi_and_identity() -> None:
    for axis in (np.array([1.0, 0, 0]), np.array([0, 0.6, 0.8]), np.array([-0.48, 0.6, 0.64])):
        rot = Rotation.from_rotvec(math.pi * axis).as_matrix()
        assert np.abs(rotvec_to_matrix(matrix_to_rotvec(rot)) - rot).max() < 1e-15 * 4
    assert not matrix_to_rotvec(np.eye(3)).any()


def test_angle_between() -> None:
    assert angle_between_deg([1, 0, 0], [0, 2, 0]) == pytest.approx(90.0)
    assert angle_between_deg([0, 0, 1], [0, math.sin(1e-9), math.cos(1e-9)]) == pytest.approx(
        math.degrees(1e-9), rel=1e-9
    )
    assert angle_between_deg([1, 0, 0], [-1, 1e-12, 0]) == pytest.approx(180.0)


def test_interpolate_is_linear_in_position_and_geodesic_in_rotation() -> None:
    t0 = pose_to_matrix(0.0, 0.0, 0.0, 10.0, 80.0, -30.0)
    w = np.array([0.3, -0.2, 0.9])
    t1 = make_transform(t0[:3, :3] @ rotvec_to_matrix(w), (1.0, 2.0, -4.0))
    assert np.abs(interpolate(t0, t1, 0.0) - t0).max() < 1e-15
    assert np.abs(interpolate(t0, t1, 1.0) - t1).max() < 1e-14
    mid = interpolate(t0, t1, 0.25)
    assert mid[:3, 3] == pytest.approx([0.25, 0.5, -1.0])
    assert np.abs(mid[:3, :3] - t0[:3, :3] @ rotvec_to_matrix(0.25 * w)).max() < 1e-14
