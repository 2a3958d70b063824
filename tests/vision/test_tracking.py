"""Tracking (vision/tracking.py and detect_hole's region of interest): a frame searched around the
previous pose gives the hole the full-frame search gives on the same frame.

The two are not bit-identical: in the region the wall's RANSAC sees only the region, and the local
plane around the hole is cut at the region's edge. They must agree to well within the accuracy
the issue asks for (0.5 mm / 0.3° at the working distance), and the region's image coordinates
must come back to the full image's (a wrong offset would put the hole many mm off).
"""

import numpy as np
import pytest

from fvs_rsi.pose import abc_to_matrix, angle_between_deg, make_transform
from fvs_rsi.vision.detector import detect_hole
from fvs_rsi.vision.intrinsics import D435_848X480
from fvs_rsi.vision.tracking import ransac_trials, tracking_roi, wall_from_pose
from sim.scene import Hole
from tests.vision.scenes import CAMERA_DOWN, shot, wall_ahead


def detect(frame, **kwargs):
    return detect_hole(frame.depth, frame.intrinsics, CAMERA_DOWN, **kwargs)


@pytest.mark.parametrize(
    ("dist_m", "x_m", "y_m", "b_deg", "c_deg"),
    [(0.45, 0.03, -0.02, 8.0, -5.0), (0.6, -0.06, 0.03, -12.0, 6.0), (0.9, 0.1, 0.05, 4.0, 15.0)],
)
def test_tracked_and_full_frame_agree_on_the_same_frames(dist_m, x_m, y_m, b_deg, c_deg):
    scene = wall_ahead(dist_m, holes=(Hole(x_m, y_m, 0.02),), b_deg=b_deg, c_deg=c_deg)
    centre_mm, axis_deg, radius_mm = [], [], []
    for seed in range(6):
        frame = shot(scene, seed=seed)  # the realistic artifacts
        full = detect(frame)
        assert full.found and full.selection == "only"
        # The previous frame's pose: the hole a few mm away from where it is now.
        previous = full.t_cam_hole.copy()
        previous[:3, 3] += (0.004, -0.003, 0.005)
        assert tracking_roi(previous, D435_848X480, 0.15) is not None
        tracked = detect(frame, previous=previous)
        assert tracked.found
        if tracked.selection != "tracked":
            # Not found with confidence in the region: the full frame's answer, exactly.
            assert tracked.selection == "only"
            np.testing.assert_array_equal(tracked.t_cam_hole, full.t_cam_hole)
            continue
        assert tracked.candidates == full.candidates
        centre_mm.append(np.linalg.norm(tracked.t_cam_hole[:3, 3] - full.t_cam_hole[:3, 3]) * 1e3)
        axis_deg.append(angle_between_deg(tracked.t_cam_hole[:3, 2], full.t_cam_hole[:3, 2]))
        radius_mm.append(abs(tracked.radius_m - full.radius_m) * 1e3)
        # The frame's x axis (from the reference direction) is the same one.
        assert angle_between_deg(tracked.t_cam_hole[:3, 0], full.t_cam_hole[:3, 0]) < 0.5
    assert len(centre_mm) >= 4
    # Measured (0.45 / 0.6 / 0.9 m): centre apart 0.02 / 0.07 / 0.19 mm median, 0.56 mm at most;
    # axes 0.1° at most; radii 0.32 mm median at 0.9 m (a rim of 10 px), 0.41 at most.
    assert np.median(centre_mm) < 0.3 and max(centre_mm) < 1.0
    assert np.median(axis_deg) < 0.1 and max(axis_deg) < 0.3
    assert np.median(radius_mm) < 0.5 and max(radius_mm) < 0.8


def test_a_frame_without_the_previous_hole_nearby_is_searched_in_full():
    # The previous pose is 0.2 m off: the region holds no hole, the full frame finds the same
    # hole as a search without a previous pose, exactly.
    frame = shot(wall_ahead(0.6, holes=(Hole(-0.05, 0.02, 0.02),)), seed=3)
    full = detect(frame)
    previous = full.t_cam_hole.copy()
    previous[:3, 3] += (0.2, 0.1, 0.0)
    tracked = detect(frame, previous=previous)
    assert tracked.found and tracked.selection == "only"
    np.testing.assert_array_equal(tracked.t_cam_hole, full.t_cam_hole)
    assert tracked.radius_m == full.radius_m and tracked.quality == full.quality


def test_ransac_trials_is_the_textbook_bound():
    # log(1 − 0.999)/log(1 − ε³): 51.7 samples for half the points inliers, 9.6 for 0.8.
    assert ransac_trials(0.5, 3, 100, 1) == 52
    assert ransac_trials(0.8, 3, 100, 1) == 10
    assert ransac_trials(0.8, 2, 100, 1) == 7  # log(0.001)/log(0.36)
    # Clamped; no usable share (none, non-finite) is the fixed count.
    assert ransac_trials(0.5, 3, 40, 1) == 40
    assert ransac_trials(0.99, 3, 64, 8) == 8
    assert ransac_trials(1.0, 3, 64, 8) == 8
    for share in (0.0, -0.1, float("nan"), float("inf")):
        assert ransac_trials(share, 3, 64, 8) == 64
    # More inliers never ask for more samples.
    counts = [ransac_trials(e, 3, 10**6, 1) for e in np.linspace(0.05, 1.0, 40)]
    assert counts == sorted(counts, reverse=True)


@pytest.mark.parametrize("flip", [False, True])
def test_the_wall_from_a_pose_is_the_walls_inverse_depth(flip):
    # A wall 0.6 m off, turned 20° and -10°: w = a·xn + b·yn + c is 1/z of its points, whichever
    # way the pose's axis points.
    t = make_transform(abc_to_matrix(0.0, 20.0, -10.0), (0.05, -0.03, 0.6))
    if flip:
        t[:3, :3] = t[:3, :3] @ np.diag([1.0, -1.0, -1.0])
    coef = wall_from_pose(t)
    assert coef is not None
    rng = np.random.default_rng(0)
    pts = t[:3, 3] + rng.uniform(-0.2, 0.2, (20, 2)) @ t[:3, :2].T  # on the wall
    rays = pts / pts[:, 2:3]
    np.testing.assert_allclose(rays @ coef, 1.0 / pts[:, 2], rtol=1e-12)


def test_no_wall_from_a_pose_whose_plane_holds_the_camera():
    t = make_transform(abc_to_matrix(0.0, 90.0, 0.0), (0.0, 0.0, 0.6))  # axis along x
    assert wall_from_pose(t) is None


@pytest.mark.parametrize("seed", range(3))
def test_a_second_hole_in_the_region_away_from_the_previous_one_is_not_fitted(seed):
    # Two holes 0.14 m apart at 0.6 m, both inside the tracked region (its reach is the local
    # plane's, 0.18 m here): only the window the previous hole's region can lie in (0.12 m) is
    # searched, so the other hole is neither fitted nor counted, and the previous one is found.
    frame = shot(wall_ahead(0.6, holes=(Hole(-0.06, 0.0, 0.02), Hole(0.08, 0.0, 0.02))), seed=seed)
    assert detect(frame).candidates == 2
    previous = np.eye(4)
    previous[:3, 3] = (-0.06, 0.0, 0.6)
    tracked = detect(frame, previous=previous)
    assert tracked.found and tracked.selection == "tracked" and tracked.candidates == 1
    # The previous hole, to the suite's accuracy of one confident find (the other is 140 mm off).
    assert np.linalg.norm(tracked.t_cam_hole[:3, 3] - (-0.06, 0.0, 0.6)) < 0.002


def test_a_hole_beyond_the_motion_margin_is_searched_in_full():
    # The previous pose 0.11 m off (stale): the hole lies in the tracked region but crosses the
    # edge of the window its region is looked for in. It is not fitted there (a region cut by
    # the window could give a biased pose): the full frame's answer, exactly.
    frame = shot(wall_ahead(0.6, holes=(Hole(-0.05, 0.02, 0.02),)), seed=3)
    full = detect(frame)
    previous = full.t_cam_hole.copy()
    previous[:3, 3] += (0.11, 0.0, 0.0)
    assert tracking_roi(previous, D435_848X480, 0.15) is not None
    tracked = detect(frame, previous=previous)
    assert tracked.found and tracked.selection == "only"
    np.testing.assert_array_equal(tracked.t_cam_hole, full.t_cam_hole)
    assert tracked.radius_m == full.radius_m and tracked.quality == full.quality
