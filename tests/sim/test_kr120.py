"""KR 120 R2500 pro kinematics: FK against poses worked out by hand, FK/IK round trips."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from fvs_rsi.pose import pose_to_matrix, rot_y_deg
from sim.kr120 import KR120_R2500_PRO_AXES, Kr120

ARM = Kr120()


def _close(t: np.ndarray, pos_m, rot) -> None:
    np.testing.assert_allclose(t[:3, 3], pos_m, atol=1e-12)
    np.testing.assert_allclose(t[:3, :3], rot, atol=1e-12)


def test_zero_pose_stretches_the_arm_along_root_x():
    # A2 = A3 = 0: lower and upper arm horizontal; x = 0.35 + 1.15 + 1.0 + 0.215,
    # z = 0.675 - 0.041 (the wrist runs 41 mm below the A3 axis); flange frame = root frame.
    _close(ARM.forward([0, 0, 0, 0, 0, 0]), [2.715, 0.0, 0.634], np.eye(3))


def test_home_has_the_lower_arm_vertical_and_the_flange_ahead():
    # KUKA home {0, -90, 90, 0, 0, 0}: A2 = -90 stands the lower arm up (z 0.675 + 1.15), the
    # upper arm is horizontal again (x 0.35 + 1.0 + 0.215, z - 0.041), flange X along root X.
    _close(ARM.forward([0, -90, 90, 0, 0, 0]), [1.565, 0.0, 1.784], np.eye(3))


def test_arm_straight_up():
    # A2 = -90, A3 = 0: upper arm vertical too; the -41 mm wrist offset now points along +X.
    _close(ARM.forward([0, -90, 0, 0, 0, 0]), [0.391, 0.0, 3.04], rot_y_deg(-90))


def test_positive_a1_turns_clockwise_seen_from_above():
    # A1 turns about -Z: +90 carries the arm from +X to -Y.
    t = ARM.forward([90, -90, 90, 0, 0, 0])
    rz_minus_90 = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    _close(t, [0.0, -1.565, 1.784], rz_minus_90)


def test_a5_plus_90_points_the_flange_down():
    # Wrist centre at (1.35, 0, 1.784); A5 about +Y turns flange X from +X to -Z.
    _close(ARM.forward([0, -90, 90, 0, 90, 0]), [1.35, 0.0, 1.784 - 0.215], rot_y_deg(90))


def test_a4_and_a6_turn_about_minus_x():
    # At home A4 and A6 are collinear with the flange X axis; both turn about -X.
    t4 = ARM.forward([0, -90, 90, 30, 0, 0])
    t6 = ARM.forward([0, -90, 90, 0, 0, 30])
    for t in (t4, t6):
        _close(t, [1.565, 0.0, 1.784], pose_to_matrix(0, 0, 0, 0, 0, -30)[:3, :3])


def _axes_strategy(margin_deg: float = 1.0):
    return st.tuples(
        *(
            st.floats(ax.min_deg + margin_deg, ax.max_deg - margin_deg)
            for ax in KR120_R2500_PRO_AXES
        )
    )


@settings(max_examples=300, deadline=None)
@given(_axes_strategy())
def test_every_ik_branch_reproduces_the_pose(axes):
    t = ARM.forward(axes)
    branches = ARM.inverse_all(t, axes)
    assert branches, "a pose computed by FK must be reachable"
    for sol in branches:
        # 1e-8: the accuracy floor next to the wrist singularity (see sim.kr120); elsewhere
        # the error is ~1e-15. Either is far below the wire's 0.1 µm.
        np.testing.assert_allclose(ARM.forward(sol), t, atol=1e-8)


@settings(max_examples=300, deadline=None)
@given(_axes_strategy(), st.tuples(*(st.floats(-2.0, 2.0) for _ in range(6))))
def test_ik_seeded_nearby_returns_the_original_axes(axes, seed_offset):
    # Away from the singularities the original branch is the one nearest a nearby seed. At
    # them two branches meet: wrist (A5 = 0), stretched elbow (A3 = the wrist offset angle
    # atan2(a2, c3) = -2.35°), wrist centre on the A1 axis.
    elbow_deg = -axes[2] + math.degrees(math.atan2(ARM.a2_m, ARM.c3_m))
    assume(abs(math.sin(math.radians(axes[4]))) > 0.1)
    assume(abs(math.sin(math.radians(elbow_deg))) > 0.1)
    t = ARM.forward(axes)
    wrist_centre = t[:3, 3] - t[:3, 0] * ARM.c4_m
    assume(math.hypot(wrist_centre[0], wrist_centre[1]) > 0.1)
    seed = [q + d for q, d in zip(axes, seed_offset, strict=True)]
    np.testing.assert_allclose(ARM.inverse(t, seed), axes, atol=1e-6)


def test_wrist_singularity_keeps_a4_from_the_seed():
    axes = (10.0, -80.0, 100.0, 25.0, 0.0, -40.0)
    t = ARM.forward(axes)
    sol = ARM.inverse(t, axes)
    assert sol is not None
    assert sol[3] == pytest.approx(25.0)
    np.testing.assert_allclose(ARM.forward(sol), t, atol=1e-9)


def test_ik_keeps_turning_past_a_limit_instead_of_wrapping():
    # A6 at 349°: a further 2° shows as 351° (past the +350° limit), not as -9°.
    axes = (0.0, -70.0, 110.0, 0.0, -40.0, 349.0)
    target = ARM.forward((0.0, -70.0, 110.0, 0.0, -40.0, 351.0))
    sol = ARM.inverse(target, axes)
    assert sol is not None and sol[5] == pytest.approx(351.0)


def test_out_of_reach_has_no_solution():
    assert ARM.inverse(pose_to_matrix(4.0, 0.0, 1.0, 0, 0, 0), (0, -90, 90, 0, 0, 0)) is None
    assert ARM.inverse_all(pose_to_matrix(0.0, 0.0, 6.0, 0, 0, 0), (0, -90, 90, 0, 0, 0)) == []


def test_axis_table_is_data():
    with pytest.raises(ValueError, match="6 axes"):
        Kr120(axes=KR120_R2500_PRO_AXES[:5])
    assert [ax.max_speed_deg_s for ax in ARM.axes] == [156, 156, 156, 330, 330, 615]
