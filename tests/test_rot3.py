"""The float rotations of the 4 ms path against numpy and scipy, to 1e-12, over random inputs."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from fvs_rsi import rot3

angles = st.floats(-180.0, 180.0, allow_nan=False)
b_angles = st.floats(-90.0, 90.0, allow_nan=False)
rotvecs = st.tuples(*[st.floats(-3.0, 3.0, allow_nan=False)] * 3)
vectors = st.tuples(*[st.floats(-10.0, 10.0, allow_nan=False)] * 3)
rotations = st.tuples(angles, b_angles, angles).map(lambda abc: rot3.from_abc_deg(*abc))
poses = st.tuples(rotations, vectors)


def as_matrix(r: rot3.Rot) -> np.ndarray:
    return np.array(r).reshape(3, 3)


def as_transform(pose: rot3.Pose) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = as_matrix(pose[0])
    t[:3, 3] = pose[1]
    return t


def close(a: np.ndarray, b: np.ndarray, tol: float = 1e-12) -> bool:
    return bool(np.abs(np.asarray(a) - np.asarray(b)).max() < tol)


@given(angles, b_angles, angles)
@settings(max_examples=300, deadline=None)
def test_abc_is_scipy_zyx_and_reads_back(a: float, b: float, c: float) -> None:
    r = rot3.from_abc_deg(a, b, c)
    wanted = Rotation.from_euler("ZYX", [a, b, c], degrees=True).as_matrix()
    assert close(as_matrix(r), wanted)
    assert close(as_matrix(rot3.from_abc_deg(*rot3.to_abc_deg(r))), as_matrix(r))


@given(rotvecs)
@settings(max_examples=300, deadline=None)
def test_rotvec_is_scipy_and_its_angle_is_its_norm(w: rot3.Vec3) -> None:
    r = rot3.from_rotvec(*w)
    assert close(as_matrix(r), Rotation.from_rotvec(w).as_matrix())
    wanted_deg = math.degrees(Rotation.from_matrix(as_matrix(r)).magnitude())
    assert abs(rot3.angle_deg(r) - wanted_deg) < 1e-10  # scipy's own rounding near 180°


@given(rotations, rotations, vectors)
@settings(max_examples=300, deadline=None)
def test_products_are_numpys(a: rot3.Rot, b: rot3.Rot, v: rot3.Vec3) -> None:
    ma, mb = as_matrix(a), as_matrix(b)
    assert close(as_matrix(rot3.mul(a, b)), ma @ mb)
    assert close(as_matrix(rot3.transpose(a)), ma.T)
    assert close(rot3.rotate(a, v), ma @ np.array(v))
    wanted = math.degrees(Rotation.from_matrix(ma.T @ mb).magnitude())
    assert abs(rot3.relative_angle_deg(a, b) - wanted) < 1e-10


@given(poses, poses)
@settings(max_examples=300, deadline=None)
def test_compose_and_relative_are_numpys(a: rot3.Pose, b: rot3.Pose) -> None:
    ta, tb = as_transform(a), as_transform(b)
    assert close(as_transform(rot3.compose(a, b)), ta @ tb)
    assert close(as_transform(rot3.relative(a, b)), np.linalg.inv(ta) @ tb, 1e-11)
    assert close(as_transform(rot3.of_rows(ta.tolist())), ta)
    assert close(np.array(rot3.transform_rows(*a)), ta)


def test_small_angles_keep_their_digits() -> None:
    # acos of the trace would give 0 (or 1e-6°) here; the skew part keeps the angle.
    assert math.isclose(rot3.angle_deg(rot3.from_rotvec(1e-9, 0.0, 0.0)), math.degrees(1e-9))
    assert rot3.angle_deg(rot3.IDENTITY) == 0.0
    assert math.isclose(rot3.angle_deg(rot3.from_rotvec(0.0, math.pi, 0.0)), 180.0)


def test_a_non_finite_rotation_has_no_angle() -> None:
    # NaN, so that every "angle <= limit" check refuses it.
    for bad in (math.nan, math.inf, -math.inf):
        r = (bad, *rot3.IDENTITY[1:])
        assert math.isnan(rot3.angle_deg(r))
        assert not rot3.angle_deg(r) <= 180.0


@given(rotations, rotations, rotvecs)
@settings(max_examples=500, deadline=None)
def test_relative_angle_is_the_angle_of_the_product_to_the_bit(
    a: rot3.Rot, b: rot3.Rot, w: rot3.Vec3
) -> None:
    # The written-out form must give the very float of angle_deg(aᵀ·b): the RIst gate and the
    # new-hole gate compare it against their limits.
    near = rot3.mul(a, rot3.from_rotvec(w[0] * 1e-5, w[1] * 1e-5, w[2] * 1e-5))
    for other in (b, near, a):
        assert rot3.relative_angle_deg(a, other) == rot3.angle_deg(
            rot3.mul(rot3.transpose(a), other)
        )
    bad = (math.nan, *b[1:])
    assert math.isnan(rot3.relative_angle_deg(a, bad))


@given(rotations, vectors)
@settings(max_examples=300, deadline=None)
def test_rotate_is_the_row_products(r: rot3.Rot, v: rot3.Vec3) -> None:
    x, y, z = v
    rows = [(r[3 * i] * x + r[3 * i + 1] * y) + r[3 * i + 2] * z for i in range(3)]
    assert rot3.rotate(r, v) == tuple(rows)
