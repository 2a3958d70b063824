"""fvs_rsi.scan.workspace: where the camera will be, and the checks before anything moves."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi.config import PoscorrLimits
from fvs_rsi.control.rkorr import apply_relative_correction
from fvs_rsi.pose import angle_between_deg, invert, rotation_angle_deg
from fvs_rsi.scan.grid import GridError, Viewpoint
from fvs_rsi.scan.workspace import camera_pose_at, check_workspace, envelope_check, swing
from sim import paper_scenario

HOLE = paper_scenario.hole_in_base()
MOUNT = paper_scenario.mount_matrix()
START = paper_scenario.flange_start_matrix()

unit = st.tuples(*(st.floats(-1, 1),) * 3).map(np.array).filter(lambda v: np.linalg.norm(v) > 0.1)


@settings(max_examples=50, deadline=None)
@given(a=unit, b=unit)
def test_swing_is_the_smallest_rotation_between_two_axes(a: np.ndarray, b: np.ndarray) -> None:
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    if angle_between_deg(a, b) > 179.0:
        return
    rot = swing(a, b)
    np.testing.assert_allclose(rot @ a, b, atol=1e-9)
    assert rotation_angle_deg(rot) == pytest.approx(angle_between_deg(a, b), abs=1e-6)


def test_camera_keeps_its_start_roll_and_takes_the_viewpoints_position_and_axis() -> None:
    r_start = (START @ MOUNT)[:3, :3]
    vp = Viewpoint(0.6, 0.15, 10.0, -10.0)
    nominal = HOLE @ vp.t_hole_cam()
    predicted = camera_pose_at(vp, HOLE, r_start)
    np.testing.assert_allclose(predicted[:3, 3], nominal[:3, 3])
    np.testing.assert_allclose(predicted[:3, 2], nominal[:3, 2], atol=1e-12)
    # no turn about the optical axis on the way: the start's x axis, swung with the axis
    np.testing.assert_allclose(predicted[:3, :3], swing(r_start[:, 2], nominal[:3, 2]) @ r_start)
    np.testing.assert_allclose(camera_pose_at(vp, HOLE), nominal)


@pytest.mark.parametrize("frame", ["base", "tool"])
def test_envelope_check_sums_the_correction_as_the_robot_does(frame: str) -> None:
    limits = PoscorrLimits(lower_m=(-0.1, -0.2, -0.3), upper_m=(0.1, 0.2, 0.3), max_rot_deg=20.0)
    check = envelope_check(START, limits, frame)
    assert check(START) is None
    inside = apply_relative_correction(START, (0.09, -0.19, 0.29), (10.0, 5.0, -5.0), frame)
    assert check(inside) is None
    over_y = apply_relative_correction(START, (0.0, -0.21, 0.0), (0.0, 0.0, 0.0), frame)
    assert "-210 mm in Y" in check(over_y)
    turned = apply_relative_correction(START, (0.0, 0.0, 0.0), (0.0, 21.0, 0.0), frame)
    assert "rotation of 21.0 deg" in check(turned)


def test_check_workspace_names_the_first_refused_viewpoint_and_the_count() -> None:
    vps = [Viewpoint(d, 0.0, 0.0, 0.0) for d in (0.5, 0.9, 1.2)]
    t_cam_tcp = invert(MOUNT)
    far = HOLE @ vps[2].t_hole_cam() @ t_cam_tcp

    def refuse_far(t_base_tcp: np.ndarray) -> str | None:
        return "is too far" if t_base_tcp[0, 3] < far[0, 3] + 0.01 else None

    with pytest.raises(GridError) as info:
        check_workspace(vps, HOLE, MOUNT, [lambda t: None, refuse_far])
    assert str(info.value) == (
        "outside the robot's workspace: viewpoint d = 1.2 m, l = 0 m, theta = 0 deg, phi = 0 deg "
        "is too far (1 of 3 viewpoints refused)"
    )
    check_workspace(vps[:2], HOLE, MOUNT, [refuse_far])


def test_paper_start_cannot_reach_0_3_m_inside_the_default_envelope() -> None:
    # From 0.9 m to 0.3 m along a hole axis 27° off base X: about 0.53 m in X, over 0.5 m.
    check = envelope_check(START, PoscorrLimits(), "base")
    r_start = (START @ MOUNT)[:3, :3]
    with pytest.raises(GridError, match=r"d = 0.3 m.*outside the POSCORR limits -500..500 mm"):
        check_workspace([Viewpoint(0.3, 0.0, 0.0, 0.0)], HOLE, MOUNT, [check], r_start)
    check_workspace([Viewpoint(0.9, 0.0, 0.0, 0.0)], HOLE, MOUNT, [check], r_start)
