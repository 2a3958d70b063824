"""The calibration poses: within the ranges, spread over both tilt axes, nearest first."""

from __future__ import annotations

import numpy as np
import pytest

from fvs_rsi.calibrate.poses import PoseList, calibration_viewpoints


@pytest.mark.parametrize("count", [1, 3, 15, 40])
def test_poses_stay_in_the_ranges_and_come_nearest_first(count: int) -> None:
    vps = calibration_viewpoints(count)
    assert len(vps) == count
    d = [vp.d_m for vp in vps]
    assert d == sorted(d) and min(d) >= 0.45 and max(d) <= 0.9
    assert all(vp.l_m == 0.0 and vp.tilt_deg() <= 25.0 + 1e-9 for vp in vps)


def test_fifteen_poses_spread_over_distance_and_both_tilt_axes() -> None:
    vps = calibration_viewpoints(15)
    theta = np.array([vp.theta_deg for vp in vps])
    phi = np.array([vp.phi_deg for vp in vps])
    assert max(vp.d_m for vp in vps) - min(vp.d_m for vp in vps) > 0.35
    for angles in (theta, phi):
        assert angles.min() < -15.0 and angles.max() > 15.0
    assert abs(np.corrcoef(theta, phi)[0, 1]) < 0.3  # two independent axes, not one line


def test_no_poses_is_an_error() -> None:
    with pytest.raises(ValueError, match="at least one"):
        calibration_viewpoints(0)


def test_a_pose_list_is_a_route_visited_in_its_order() -> None:
    vps = calibration_viewpoints(4)
    route = PoseList(tuple(vps))
    assert route.shape == (4,) and route.viewpoints() == vps
    assert route.visiting_order() == [0, 1, 2, 3]
