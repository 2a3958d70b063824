"""fvs_rsi.scan.grid: the viewpoint grid, its poses, and the grids that cannot be scanned."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from fvs_rsi.config import CAMERA_RANGE_M, ScanConfig
from fvs_rsi.control.features import desired_transform
from fvs_rsi.pose import angle_between_deg, invert, matrix_to_pose
from fvs_rsi.scan.grid import (
    MAX_AXIS_VALUES,
    MAX_VIEWPOINTS,
    Grid,
    GridError,
    Viewpoint,
    axis_values,
    build_grid,
)


def test_default_grid_is_the_papers_example() -> None:
    grid = build_grid(ScanConfig())
    assert grid.d_m == (0.3, 0.6, 0.9, 1.2)
    assert grid.l_m == (0.0, 0.15, 0.3, 0.45)
    assert grid.theta_deg == grid.phi_deg == (-10.0, 0.0, 10.0)
    vps = grid.viewpoints()
    assert len(vps) == 144 and len(set(vps)) == 144
    # d slowest, phi fastest (the CSV's row order)
    assert vps[0] == Viewpoint(0.3, 0.0, -10.0, -10.0)
    assert vps[1] == Viewpoint(0.3, 0.0, -10.0, 0.0)
    assert vps[-1] == Viewpoint(1.2, 0.45, 10.0, 10.0)


@settings(max_examples=60, deadline=None)
@given(
    lo=st.floats(-5.0, 5.0),
    span=st.floats(0.0, 3.0),
    step=st.floats(0.01, 2.0),
)
def test_axis_values_step_from_min_and_never_pass_max(lo: float, span: float, step: float) -> None:
    values = axis_values(lo, lo + span, step)
    assert values[0] == pytest.approx(lo, abs=1e-12)
    assert all(v <= lo + span + 1e-9 for v in values)
    assert values[-1] + step > lo + span - 1e-9  # nothing left out at the end
    assert np.allclose(np.diff(values), step, atol=1e-9)


def test_viewpoint_pose_is_d_in_front_l_aside_and_turned_by_theta_then_phi() -> None:
    vp = Viewpoint(0.9, 0.15, 0.0, 0.0)
    t = vp.t_hole_cam()
    np.testing.assert_allclose(t[:3, 3], (0.15, 0.0, -0.9))  # in front of the wall (z_h into it)
    np.testing.assert_allclose(t[:3, :3], np.eye(3), atol=1e-15)
    # θ about the camera's y axis tilts the optical axis in the hole's x-z plane, towards +x for
    # θ > 0; φ about its x axis in the y-z plane, towards −y for φ > 0 (right-handed).
    z = Viewpoint(0.9, 0.0, 10.0, 0.0).t_hole_cam()[:3, 2]
    np.testing.assert_allclose(z, (math.sin(math.radians(10)), 0.0, math.cos(math.radians(10))))
    z = Viewpoint(0.9, 0.0, 0.0, 10.0).t_hole_cam()[:3, 2]
    np.testing.assert_allclose(z, (0.0, -math.sin(math.radians(10)), math.cos(math.radians(10))))


@settings(max_examples=50, deadline=None)
@given(
    d=st.floats(0.3, 2.5),
    l_m=st.floats(-0.5, 0.5),
    theta=st.floats(-40.0, 40.0),
    phi=st.floats(-40.0, 40.0),
)
def test_target_is_exactly_the_viewpoint(d: float, l_m: float, theta: float, phi: float) -> None:
    vp = Viewpoint(d, l_m, theta, phi)
    # Only a viewpoint that has the hole within the camera's depth range is a [target]; a large
    # tilt with a large offset can turn the hole behind it (d 0.3, l -0.5, θ -31°).
    assume(vp.t_cam_hole()[2, 3] >= CAMERA_RANGE_M[0])
    np.testing.assert_allclose(vp.t_hole_cam() @ vp.t_cam_hole(), np.eye(4), atol=1e-12)
    _, _, _, a, b, c = matrix_to_pose(vp.t_cam_hole())
    assert a == pytest.approx(0.0, abs=1e-9)  # the servo sets no a: nothing is lost
    assert b == pytest.approx(-theta) and c == pytest.approx(-phi)
    np.testing.assert_allclose(desired_transform(vp.target()), vp.t_cam_hole(), atol=1e-12)
    # the hole seen from there is d away along the hole axis
    assert invert(vp.t_cam_hole())[2, 3] == pytest.approx(-d)
    tilt = angle_between_deg(vp.t_hole_cam()[:3, 2], (0.0, 0.0, 1.0))
    assert vp.tilt_deg() == pytest.approx(tilt, abs=1e-6)


def test_visiting_order_visits_each_once_in_neighbour_steps() -> None:
    grid = build_grid(ScanConfig())
    order = grid.visiting_order()
    assert sorted(order) == list(range(144))
    index = np.array([np.unravel_index(i, grid.shape) for i in order])
    steps = np.abs(np.diff(index, axis=0)).sum(axis=1)
    assert np.all(steps == 1)


@pytest.mark.parametrize(
    ("update", "message"),
    [
        ({"d_m": (0.2, 1.2, 0.3)}, "nearer than the camera's minimum range 0.3 m"),
        ({"d_m": (0.3, 3.2, 0.3)}, "beyond its range 3 m"),
        ({"d_m": (2.0, 2.9, 0.3), "l_m": (0.0, 1.2, 0.6)}, "scan.d_m, scan.l_m: the hole would"),
        ({"theta_deg": (-70, 70, 70), "phi_deg": (-70, 70, 70)}, "tilt the camera 83 deg off"),
        ({"d_m": (0.3, 3.0, 0.001)}, f"at most {MAX_AXIS_VALUES}"),
        (
            {"d_m": (0.3, 2.3, 0.02), "l_m": (0.0, 1.0, 0.01)},
            f"at most {MAX_VIEWPOINTS}",
        ),
    ],
)
def test_grids_that_cannot_be_scanned_are_refused(update: dict, message: str) -> None:
    with pytest.raises(GridError, match=message):
        build_grid(ScanConfig(**update))


def test_edge_of_the_camera_range_is_allowed() -> None:
    grid = build_grid(ScanConfig(d_m=(0.3, 3.0, 0.9), l_m=(0.0, 0.0, 0.1)))
    assert grid.d_m == (0.3, 1.2, 2.1, 3.0)


@pytest.mark.parametrize(
    ("triple", "message"),
    [
        ((0.3, 1.2, 0.0), "step must be > 0"),
        ((0.3, 1.2, -0.3), "step must be > 0"),
        ((1.2, 0.3, 0.3), "empty range: min 1.2 > max 0.3"),
        ((0.3, float("nan"), 0.3), "finite number"),
    ],
)
def test_config_refuses_empty_ranges_and_bad_steps(triple: tuple, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ScanConfig(d_m=triple)


def test_single_value_ranges_make_a_one_viewpoint_grid() -> None:
    grid = build_grid(
        ScanConfig(d_m=(0.6, 0.6, 0.1), l_m=(0, 0, 1), theta_deg=(0, 0, 1), phi_deg=(5, 5, 1))
    )
    assert grid == Grid((0.6,), (0.0,), (0.0,), (5.0,))
