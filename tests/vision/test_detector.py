import math
import time
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi.config import VisionConfig
from fvs_rsi.pose import abc_to_matrix, angle_between_deg, make_transform
from fvs_rsi.vision.detector import (
    REASONS,
    SELECTIONS,
    DetectorParams,
    _bore_side,
    _deeper_beyond_chance,
    _effective_points,
    _out_of_the_window,
    _plane_axes,
    _rays,
    detect_hole,
)
from fvs_rsi.vision.intrinsics import D435_848X480, Intrinsics
from fvs_rsi.vision.tracking import tracking_roi
from sim.d435 import IDEAL, DepthArtifacts, SyntheticD435
from sim.scene import Hole, Sphere
from tests.vision.scenes import CAMERA_DOWN, D435_ARTIFACTS, shot, wall_ahead

# The noise model these tests were written for: stereo noise and shadow, no invalid patches, and
# none of the realistic edge artifacts. Those became the defaults (issue #11), which silently
# turned these tests' input realistic; the realistic frames are tested on their own below
# (D435_ARTIFACTS, and the strict xfail for the far, off-axis misses a random draw here found).
NO_PATCHES = DepthArtifacts(
    flying_pixel_share=(0.0, 0.0),
    rim_dropout_max=0.0,
    invalid_patches_per_frame=0.0,
    close_speckle_max=0.0,
)
MIN_QUALITY = VisionConfig().min_quality


def errors(det, truth: np.ndarray) -> tuple[float, float]:
    centre_mm = float(np.linalg.norm(det.t_cam_hole[:3, 3] - truth[:3, 3])) * 1e3
    return centre_mm, angle_between_deg(det.t_cam_hole[:3, 2], truth[:3, 2])


def detect(frame, **kwargs):
    return detect_hole(frame.depth, frame.intrinsics, CAMERA_DOWN, **kwargs)


def test_accuracy_at_0_6_m_head_on():
    # The target at 0.5-0.7 m on realistic frames: centre median <= 0.5 mm, axis 0.3°.
    cam = SyntheticD435(seed=11)
    dets = [(detect(f), f) for f in (cam.render(wall_ahead(0.6), np.eye(4)) for _ in range(12))]
    used = [(d, f) for d, f in dets if d.found and d.score >= MIN_QUALITY]
    assert len(used) >= 11
    errs = np.array([errors(d, f.t_cam_hole) for d, f in used])
    assert np.median(errs[:, 0]) < 0.5 and np.median(errs[:, 1]) < 0.3
    assert np.all(errs[:, 0] < 2.0)
    assert np.median([d.radius_m for d, _ in used]) == pytest.approx(0.02, abs=0.001)


@pytest.mark.parametrize(
    ("x", "y", "b", "c"), [(0.1, 0.05, 10.0, -5.0), (-0.15, -0.08, -8.0, 10.0), (0.2, 0.1, 5, 5)]
)
def test_accuracy_at_0_6_m_oblique(x, y, b, c):
    # Benchmark at 0.5-0.7 m over the scan ranges: median 0.22 mm, p95 0.55 mm, axis p95 0.03°.
    cam = SyntheticD435(seed=7)
    scene = wall_ahead(0.6, holes=(Hole(x, y, 0.02),), b_deg=b, c_deg=c)
    frames = [cam.render(scene, np.eye(4)) for _ in range(8)]
    errs = np.array([errors(d, f.t_cam_hole) for f in frames if (d := detect(f)).found])
    assert len(errs) >= 7
    assert np.median(errs[:, 0]) < 1.0 and np.median(errs[:, 1]) < 0.3


def test_x_axis_follows_the_reference_direction():
    frame = shot(wall_ahead(0.7, b_deg=8.0), seed=1)
    ref = abc_to_matrix(30.0, 0.0, 0.0) @ np.array([0.0, 1.0, 0.0])
    det = detect_hole(frame.depth, frame.intrinsics, ref)
    n = det.t_cam_hole[:3, 2]
    expected_x = ref - (ref @ n) * n
    assert angle_between_deg(det.t_cam_hole[:3, 0], expected_x) < 0.2
    r = det.t_cam_hole[:3, :3]
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-9)
    assert np.linalg.det(r) == pytest.approx(1.0)
    assert n[2] > 0.9  # the axis points into the wall, away from the camera


def test_float_metres_and_z16_give_the_same_hole():
    frame = shot(wall_ahead(0.8, holes=(Hole(0.05, 0.0, 0.02),)), seed=2)
    a = detect(frame)
    b = detect_hole(frame.depth * 0.001, frame.intrinsics, CAMERA_DOWN)
    assert a.found and b.found
    np.testing.assert_allclose(a.t_cam_hole, b.t_cam_hole, atol=2e-4)


def test_noise_grows_with_distance_and_the_plane_rms_follows_it():
    arts = replace(NO_PATCHES, close_speckle_max=0.0)  # the plain noise law, no close-range boost
    near = detect(shot(wall_ahead(0.4), seed=3, artifacts=arts))
    far = detect(shot(wall_ahead(1.2), seed=3, artifacts=arts))
    assert near.found and far.found
    # σ_z = z²·0.08/(425·0.05): 0.6 mm at 0.4 m, 5.4 mm at 1.2 m.
    assert near.quality.plane_rms_m == pytest.approx(0.0006, rel=0.3)
    assert far.quality.plane_rms_m == pytest.approx(0.0054, rel=0.3)


def median_error(scene, artifacts, frames: int = 8, seed: int = 4) -> tuple[int, float]:
    """Finds the service would use, and their median centre error (mm), over a few frames."""
    cam = SyntheticD435(artifacts=artifacts, seed=seed)
    errs = []
    for _ in range(frames):
        frame = cam.render(scene, np.eye(4))
        det = detect(frame)
        if det.found and det.score >= MIN_QUALITY:
            errs.append(errors(det, frame.t_cam_hole)[0])
    return len(errs), float(np.median(errs)) if errs else math.inf


def test_nothing_behind_the_hole():
    scene = wall_ahead(0.6, holes=(Hole(0.05, 0.03, 0.02),), back_wall_m=None)
    found, err_mm = median_error(scene, D435_ARTIFACTS)
    assert found >= 7 and err_mm < 1.0


# Each artifact at its worst setting (the ranges) on top of sim.d435.REALISTIC.
WORST = {
    "flying": replace(D435_ARTIFACTS, flying_pixel_share=(0.5, 0.5), flying_band_px=3,
                      flying_beyond_m=0.05),
    "dropout": replace(D435_ARTIFACTS, rim_dropout_max=0.25),
    "patches": replace(D435_ARTIFACTS, invalid_patches_per_frame=3.0),
}  # fmt: skip


@pytest.mark.parametrize(
    ("name", "back_wall_m"), [(n, b) for b in (None, 0.05, 2.0) for n in sorted(WORST)]
)
def test_each_artifact_at_its_worst(name, back_wall_m):
    scene = wall_ahead(0.6, holes=(Hole(0.1, 0.0, 0.02),), b_deg=10.0, back_wall_m=back_wall_m)
    found, err_mm = median_error(scene, WORST[name])
    assert found >= 6 and err_mm < 1.0


def test_a_tilted_surface_behind_the_hole():
    scene = wall_ahead(0.6, back_wall_m=0.05, back_wall_tilt_deg=40.0)
    found, err_mm = median_error(scene, D435_ARTIFACTS)
    assert found >= 7 and err_mm < 1.0


@pytest.mark.parametrize("dist", [0.31, 0.35, 0.4, 0.45])
def test_close_range_speckle_and_noise(dist):
    found, err_mm = median_error(wall_ahead(dist), D435_ARTIFACTS)
    assert found >= 6 and err_mm < 1.0


@pytest.mark.parametrize("hole_x", [0.482, 0.49, 0.505, 0.515])
def test_hole_cut_by_the_image_border_is_never_a_confident_wrong_pose(hole_x):
    # At 0.5 m the image's right edge (column 847) is at x = (847 − 423.5)/425·0.5 = 0.498 m:
    # each of these rims (hole_x ± 0.02 m) crosses it.
    frame = shot(wall_ahead(0.5, holes=(Hole(hole_x, 0.0, 0.02),)), artifacts=NO_PATCHES)
    assert not frame.hole_visible
    det = detect(frame)
    if det.found:
        assert errors(det, frame.t_cam_hole)[0] < 2.0
    else:
        assert det.reason in ("hole_cut_by_border", "no_hole")


def test_hole_half_outside_the_image_is_reported_as_cut():
    frame = shot(wall_ahead(0.5, holes=(Hole(0.498, 0.0, 0.02),)), artifacts=NO_PATCHES)
    det = detect(frame)
    assert not det.found and det.reason == "hole_cut_by_border"
    assert det.t_cam_hole is None and det.score == 0.0


def test_two_holes_nearest_the_image_centre_or_the_previous_estimate():
    holes = (Hole(0.12, 0.05, 0.02), Hole(-0.05, -0.02, 0.02))
    cam = SyntheticD435(artifacts=NO_PATCHES, seed=5)
    centre_err, followed_err = [], []
    for _ in range(6):
        frame = cam.render(wall_ahead(0.7, holes=holes), np.eye(4))
        det = detect(frame)
        assert det.found and det.candidates == 2 and det.selection == "image_centre"
        centre_err.append(errors(det, frame.t_cam_holes[1])[0])
        followed = detect(frame, previous=frame.t_cam_holes[0])
        assert followed.selection == "tracked"  # found in the region around the previous hole
        followed_err.append(errors(followed, frame.t_cam_holes[0])[0])
    assert np.median(centre_err) < 1.0 and np.median(followed_err) < 1.0


def test_the_expected_radius_chooses_among_holes():
    # A 40 mm and a 20 mm hole: [vision] expected_radius_m picks one, the other is no candidate.
    holes = (Hole(0.0, 0.0, 0.04), Hole(0.15, 0.05, 0.02))
    frame = shot(wall_ahead(0.7, holes=holes), seed=3, artifacts=NO_PATCHES)
    for index, radius in ((0, 0.04), (1, 0.02)):
        det = detect(frame, params=DetectorParams(expected_radius_m=radius))
        assert det.found and det.candidates == 1
        assert det.radius_m == pytest.approx(radius, rel=0.1)
        assert errors(det, frame.t_cam_holes[index])[0] < 2.0
    det = detect(frame, params=DetectorParams(expected_radius_m=0.01, radius_tolerance=0.2))
    assert not det.found and det.t_cam_hole is None


def test_tracking_searches_around_the_previous_pose_first():
    cam = SyntheticD435(seed=9)
    scene = wall_ahead(0.6, holes=(Hole(0.05, 0.02, 0.02),))
    frames = [cam.render(scene, np.eye(4)) for _ in range(6)]
    first = detect(frames[0])
    assert first.found and first.selection == "only"
    reach_m = 0.15  # the rim and the local plane's wall around it
    roi = tracking_roi(first.t_cam_hole, frames[0].intrinsics, reach_m)
    assert roi is not None
    (v0, v1), (u0, u1) = roi
    u, v = frames[0].intrinsics.project(first.t_cam_hole[None, :3, 3])[0]
    assert u0 < u < u1 and v0 < v < v1
    assert (v1 - v0) * (u1 - u0) < 0.25 * 848 * 480
    # The thread's CPU time, not the wall clock: what another process on a loaded machine takes
    # of the core is not counted in either.
    full_s, tracked_s = [], []
    for frame in frames[1:]:
        t0 = time.thread_time()
        detect(frame)
        t1 = time.thread_time()
        det = detect(frame, previous=first.t_cam_hole)
        tracked_s.append(time.thread_time() - t1)
        full_s.append(t1 - t0)
        assert det.found and det.selection in ("tracked", "only")
        if det.score >= MIN_QUALITY:
            assert errors(det, frame.t_cam_hole)[0] < 2.0
    assert np.median(tracked_s) < np.median(full_s)
    # A previous pose far off (another place in the image): the region holds no hole, the full
    # frame is searched and the hole found all the same.
    wrong = first.t_cam_hole.copy()
    wrong[:3, 3] += (-0.25, -0.12, 0.0)
    det = detect(frames[1], previous=wrong)
    assert det.found and det.selection == "only"
    assert errors(det, frames[1].t_cam_hole)[0] < 2.0
    # Behind the camera or out of the image: no region.
    behind = first.t_cam_hole.copy()
    behind[2, 3] = -0.5
    assert tracking_roi(behind, frames[0].intrinsics, reach_m) is None


def test_clutter_in_front_of_the_wall_is_not_a_hole():
    clutter = (Sphere((0.1, 0.0, 0.55), 0.03), Sphere((-0.12, 0.06, 0.5), 0.02))
    frame = shot(wall_ahead(0.7, clutter=clutter), seed=6, artifacts=NO_PATCHES)
    det = detect(frame)
    assert det.found and det.candidates == 1
    assert errors(det, frame.t_cam_hole)[0] < 1.0


def test_the_wall_is_found_when_the_back_wall_fills_most_of_the_image():
    # A 0.3 x 0.3 m plate 1.1 m away covers a small part of the view; the back wall the rest.
    frame = shot(wall_ahead(1.1, width_m=0.3, height_m=0.3, back_wall_m=0.4), seed=8)
    det = detect(frame)
    assert det.found
    assert errors(det, frame.t_cam_hole)[0] < 2.0


@pytest.mark.parametrize("seed", range(6))
def test_no_hole_in_a_wall_with_invalid_patches(seed):
    arts = DepthArtifacts(invalid_patches_per_frame=6.0)
    frame = shot(
        wall_ahead(0.4 + 0.15 * seed, holes=(), b_deg=3.0 * seed), seed=seed, artifacts=arts
    )
    det = detect(frame)
    assert not det.found and det.t_cam_hole is None


@pytest.mark.parametrize("share", [0.25, 1.0])
def test_hole_sized_invalid_patches_with_border_outliers_are_never_a_hole(share):
    # A round blob of no depth the size of the hole looked for (20 mm at 0.6-1.0 m: 8-14 px),
    # its border keeping depths with a wrong disparity in front and behind alike (a D435's low-
    # texture or specular spot). Those behind the wall alone are not a depth edge: B9's rule
    # (3 of them in the band) took 144 of 200 such views for a hole, main's 136.
    arts = replace(D435_ARTIFACTS, invalid_patches_per_frame=6.0, patch_edge_outlier_share=share)
    params = DetectorParams(expected_radius_m=0.02)
    for seed in range(12):
        dist = 0.6 + 0.04 * seed
        radius_px = 425.0 * 0.02 / dist
        cam_arts = replace(arts, patch_radius_px=(0.8 * radius_px, 1.2 * radius_px))
        scene = wall_ahead(dist, holes=(), b_deg=2.0 * seed)
        det = detect(shot(scene, seed=seed, artifacts=cam_arts), params=params)
        assert not det.found, (seed, det.radius_m, det.score)


def test_a_depth_edge_is_off_wall_pixels_behind_beyond_chance():
    # Wilcoxon's signed-rank tail, one-sided, against 1e-4: 14 pixels all behind the wall have a
    # tail of 2^-14 (a depth edge), 13 of 2^-13 (not); a blob's symmetric outliers never.
    assert _deeper_beyond_chance(np.linspace(0.01, 0.1, 14))
    assert not _deeper_beyond_chance(np.linspace(0.01, 0.1, 13))
    mirror = np.linspace(0.01, 0.1, 200)
    assert not _deeper_beyond_chance(np.concatenate((mirror, -mirror)))
    assert not _deeper_beyond_chance(np.zeros(0))
    # 60 behind and 20 in front, those in front the nearer to the wall: a hole's rim, not a
    # sign count's 4e-6 but the ranks' 1e-14.
    assert _deeper_beyond_chance(np.concatenate((np.linspace(0.02, 0.2, 60), -np.full(20, 0.01))))


def test_off_wall_pixels_reaching_out_of_the_window_are_another_surface():
    # A candidate's window: the background beyond the wall's outline along its right edge,
    # reached from the blob's side by a chain of off-wall pixels; a blob's border outliers
    # (isolated, or a clump) inside. Only what goes on out of the window is another surface.
    off = np.zeros((12, 14), dtype=bool)
    off[:, 12:] = True  # the background, to the window's right edge
    off[5, 8:12] = True  # a chain to it
    off[3, 3] = True
    off[6:8, 6:8] = True
    off[0, 5] = True  # a pixel on the top edge: out of the window too
    out = _out_of_the_window(off)
    expected = np.zeros_like(off)
    expected[:, 12:] = True
    expected[5, 8:12] = True
    expected[0, 5] = True
    assert np.array_equal(out, expected)
    assert not _out_of_the_window(np.zeros((5, 5), dtype=bool)).any()


def test_a_blob_beside_the_walls_outline_is_no_hole():
    # A wall's image-right outline at 1.4 m, the back wall 0.5 m behind it, and a blob of no
    # depth of the hole's size (f·20 mm/z = 6.1 px) 1.5-2 px from the outline, its border ragged
    # as a D435's (half the pixels within ±1.5 px of it dropped). Where the ragged border joins
    # the blob to the background, the background's pixels are off the wall and behind it, but
    # they are another surface, not one seen through a rim: main took 4 of these 60 for holes.
    z_m = 1.4
    scene = wall_ahead(z_m, holes=(), width_m=1.0, back_wall_m=0.5, thickness_m=0.0)
    depth = shot(scene, seed=1, artifacts=replace(IDEAL, subpixel_rms_px=0.08)).depth
    row = depth[240].astype(int)
    outline = int(np.nonzero(np.abs(row - 1400) < 60)[0].max())  # the wall's last column
    assert abs(int(row[outline + 3]) - 1900) < 60  # the back wall beyond it
    v, u = np.mgrid[0:480, 0:848]
    r_px = 425.0 * 0.02 / z_m
    params = DetectorParams(expected_radius_m=0.02)
    for gap_px in (1.5, 2.0):
        dist = np.hypot(u - (outline - gap_px - r_px), v - 240.0)
        border = np.abs(dist - r_px) < 1.5
        for seed in range(30):
            ragged = border & (np.random.default_rng(seed).random(dist.shape) < 0.5)
            blob = depth.copy()
            blob[(dist < r_px - 1.5) | ragged] = 0
            det = detect_hole(blob, D435_848X480, CAMERA_DOWN, params=params)
            assert not det.found, (gap_px, seed, det.score)


@pytest.mark.parametrize("n", [5, 14, 40, 80, 81, 300])
def test_the_signed_rank_tail_is_scipys(n):
    # The detector's own tail (exact up to 80 pixels, the normal approximation beyond) against
    # scipy.stats.wilcoxon's, one-sided: the same decision at the level, and the same tail
    # where it is exact; scipy's call costs some 0.36 ms against 0.013 ms, eight a frame.
    from scipy.stats import wilcoxon

    from fvs_rsi.vision.detector import _signed_rank_tails

    rng = np.random.default_rng(n)
    for shift in (0.0, 0.3, 0.8, 1.5):
        x = rng.normal(shift, 1.0, n)
        ranks = np.empty(n)
        ranks[np.argsort(np.abs(x), kind="stable")] = np.arange(1, n + 1)
        w_plus = int(ranks[x > 0.0].sum())
        ref = wilcoxon(x, alternative="greater", method="exact" if n <= 80 else "approx")
        if n <= 80:
            assert float(_signed_rank_tails(n)[w_plus]) == pytest.approx(ref.pvalue, rel=1e-9)
        if not 10**-4.05 < ref.pvalue < 10**-3.95:  # clear of the level itself
            assert _deeper_beyond_chance(x) is bool(ref.pvalue < 1e-4)


def test_an_invalid_patch_over_the_rim_gives_no_confident_wrong_pose():
    frame = shot(wall_ahead(0.6), seed=1, artifacts=NO_PATCHES)
    depth = frame.depth.copy()
    u, v = np.meshgrid(np.arange(848), np.arange(480))
    depth[(u - 435) ** 2 + (v - 235) ** 2 < 12**2] = 0  # covers the rim's right part
    det = detect_hole(depth, frame.intrinsics, CAMERA_DOWN)
    if det.found and det.score >= MIN_QUALITY:  # confident: what the service would use
        assert errors(det, frame.t_cam_hole)[0] < 2.0
    else:
        assert det.reason in REASONS or det.score < MIN_QUALITY


def test_no_valid_depth_and_no_plane():
    intr = D435_848X480
    assert detect_hole(np.zeros((480, 848), np.uint16), intr).reason == "no_valid_depth"
    beyond = np.full((480, 848), 5.0)  # all beyond the detector's range
    assert detect_hole(beyond, intr).reason == "no_valid_depth"
    rng = np.random.default_rng(0)
    scatter = rng.uniform(0.5, 3.0, (480, 848)).astype(np.float32)
    assert detect_hole(scatter, intr).reason == "no_plane"


def test_non_finite_float_depth_is_no_depth():
    frame = shot(wall_ahead(0.6), seed=2, artifacts=NO_PATCHES)
    metres = frame.depth * 0.001
    metres[:, :100] = np.nan
    metres[:40, :] = np.inf
    det = detect_hole(metres, frame.intrinsics, CAMERA_DOWN)
    assert det.found and errors(det, frame.t_cam_hole)[0] < 1.0


def test_reference_parallel_to_the_axis():
    frame = shot(wall_ahead(0.6), seed=2, artifacts=NO_PATCHES)
    det = detect_hole(frame.depth, frame.intrinsics, (0.0, 0.0, 1.0))
    assert not det.found and det.reason == "reference_parallel_to_axis"


def test_bad_inputs_raise():
    intr = D435_848X480
    with pytest.raises(ValueError, match="848x480"):
        detect_hole(np.zeros((480, 640), np.uint16), intr)
    with pytest.raises(ValueError, match="reference"):
        detect_hole(np.zeros((480, 848), np.uint16), intr, (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="reference"):
        detect_hole(np.zeros((480, 848), np.uint16), intr, (np.nan, 1.0, 0.0))
    assert set(SELECTIONS) == {"only", "image_centre", "previous", "tracked"}
    for bad in (np.zeros((480, 848), bool), np.zeros((480, 848), complex)):
        with pytest.raises(ValueError, match="integer"):
            detect_hole(bad, intr)
    with pytest.raises(ValueError, match="units"):
        detect_hole(np.zeros((480, 848), np.uint16), intr, depth_units_m=math.nan)
    with pytest.raises(ValueError, match="previous"):
        detect_hole(np.zeros((480, 848), np.uint16), intr, previous=np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="not finite"):
        replace(intr, fx=math.nan)
    with pytest.raises(ValueError, match="expected_radius_m"):
        DetectorParams(expected_radius_m=0.0)


@settings(max_examples=20, deadline=None)
@given(
    dist=st.floats(0.35, 1.2),
    x=st.floats(-0.3, 0.3),
    y=st.floats(-0.15, 0.15),
    b=st.floats(-20.0, 20.0),
    c=st.floats(-20.0, 20.0),
    seed=st.integers(0, 1000),
)
def test_found_when_in_view_and_never_confidently_wrong(dist, x, y, b, c, seed):
    scene = wall_ahead(dist, holes=(Hole(x * dist, y * dist, 0.02),), b_deg=b, c_deg=c)
    frame = shot(scene, seed=seed, artifacts=NO_PATCHES)
    det = detect(frame)
    if frame.hole_visible:
        assert det.found
    if det.found and det.score >= MIN_QUALITY:  # confident: what the service would use
        centre_mm, axis_deg = errors(det, frame.t_cam_hole)
        assert centre_mm < 2.0 and axis_deg < 1.0


# Two draws of the test above that a random run found (HYPOTHESIS_PROFILE=explore): the hole 15°
# off the image centre on a wall turned 14-15° the same way (about 30° oblique). The second was
# confident and 2.1 mm off until the bore's pull got its prior (rim_circle.irls_circle).
@pytest.mark.parametrize(
    ("dist", "x", "y", "b", "c"),
    [
        # Was missed (no_depth_edge): the mixed pixels deeper than the wall beside the rim
        # now count as its depth edge (detector._fit_circle).
        pytest.param(0.75, -0.2734375, 0.0, 14.25, 0.0),
        pytest.param(0.984375, -0.2734375, 0.0005, 15.25, 9.0),
    ],
)  # fmt: skip
def test_oblique_off_axis_draws_found_and_never_confidently_wrong(dist, x, y, b, c):
    test_found_when_in_view_and_never_confidently_wrong.hypothesis.inner_test(dist, x, y, b, c, 0)


# The same bounds on realistic frames (flying pixels, rim dropouts; no patches), at the far end of
# the range where the hole is 7-9 px across and the 2-px mixed band on each side of its rim
# moves it most.
def test_far_range_realistic_found_and_never_confidently_wrong():
    arts = replace(D435_ARTIFACTS, invalid_patches_per_frame=0.0)
    for dist, x, b in ((1.0, 0.1875, 1.0), (1.2, 0.0, 0.0)):
        scene = wall_ahead(dist, holes=(Hole(x * dist, 0.0, 0.02),), b_deg=b)
        for seed in range(20):
            frame = shot(scene, seed=seed, artifacts=arts)
            det = detect(frame)
            assert det.found, (dist, seed, det.reason)
            if det.score >= MIN_QUALITY:
                centre_mm, axis_deg = errors(det, frame.t_cam_hole)
                assert centre_mm < 2.0 and axis_deg < 1.0, (dist, seed, centre_mm)


def test_beyond_the_range_a_find_is_never_confidently_wrong():
    # At 1.5 m a pixel is 3.5 mm on the wall: a centre 1.5 px off is a wrong find (5 mm), and
    # both centre estimates are that far off now and then (the surface 2 m behind is out of
    # range: the hole shows nothing behind it, its mixed pixels spread over 2 m). Before, the
    # score judged the centre in pixels: 24 of 44 confident finds here were 5-7.7 mm off.
    for radius in (0.03, 0.05):
        scene = wall_ahead(1.5, holes=(Hole(0.1, 0.05, radius),), back_wall_m=2.0)
        params = DetectorParams(expected_radius_m=radius)
        for seed in range(30):
            frame = shot(scene, seed=seed)
            det = detect(frame, params=params)
            if det.found and det.score >= MIN_QUALITY:
                centre_mm, axis_deg = errors(det, frame.t_cam_hole)
                assert centre_mm < 5.0 and axis_deg < 2.0, (radius, seed, centre_mm)


@pytest.mark.parametrize("dist", [0.45, 0.6])
def test_a_small_hole_at_working_range_is_found_in_every_frame(dist):
    # A 10 mm hole at 0.45-0.6 m is a rim of 7-9 px, its centre known to half a pixel (well
    # under a millimetre). Judged by the rim fit's own sigma in pixels (0.1-0.4 px) and by
    # disagreements over 1 px, 1 frame in 30 was doubted here before.
    scene = wall_ahead(dist, holes=(Hole(0.03, 0.02, 0.01),))
    params = DetectorParams(expected_radius_m=0.01)
    for seed in range(30):
        frame = shot(scene, seed=seed)
        det = detect(frame, params=params)
        assert det.found and det.score >= MIN_QUALITY, (seed, det.reason, det.score)
        assert errors(det, frame.t_cam_hole)[0] < 2.0


@pytest.mark.parametrize("b_deg", [0.0, 15.0])
def test_a_small_rim_pinned_by_its_area_is_found_despite_a_ragged_rim_fit(b_deg):
    # A 10 mm hole at 0.6 m (a rim of 7 px) with a surface 5 cm behind, tilted 30°: now and then
    # a dropout and the mixed band leave the rim fit near its checks' limits while the area fit
    # pins the centre. Seed 4 at 15°: rim quality 0.15, the rim fit 4.0 mm off, the area fit
    # 1.3 mm, the reported centre 1.4 mm, 98 % of it the area's; seed 12 head-on: 0.44, 2.1,
    # 0.6 and 0.9 mm, 74 %. The rim's ramps sank the whole score all the same (0.15 and 0.44:
    # missed; every other frame within 1.4 mm).
    scene = wall_ahead(
        0.6, holes=(Hole(0.03, 0.0, 0.01),), b_deg=b_deg, back_wall_m=0.05, back_wall_tilt_deg=30.0
    )
    arts = replace(D435_ARTIFACTS, invalid_patches_per_frame=0.0)
    params = DetectorParams(expected_radius_m=0.01)
    for seed in range(20):
        frame = shot(scene, seed=seed, artifacts=arts)
        det = detect(frame, params=params)
        assert det.found and det.score >= MIN_QUALITY, (seed, det.reason, det.score)
        assert errors(det, frame.t_cam_hole)[0] < 2.0, seed


def test_a_sphere_too_near_to_measure_is_not_a_hole():
    # A sphere under the camera's minimum range (0.3 m) has no depth: a round blob without depth
    # in the wall, of the expected radius there (12 mm at 0.2 m looks like 21 mm at 0.36 m),
    # with mixed pixels at its edge. Those lie mostly in front of the wall; a hole's lie behind
    # it (bench_vision's hole-less views, seeds 2 and 3: one confident false find each; 8 of 8
    # here were found with quality 0.77-1.0 before the check).
    scene = wall_ahead(0.36, holes=(), clutter=(Sphere((0.01, 0.0, 0.2), 0.012),))
    for seed in range(8):
        det = detect(shot(scene, seed=seed))
        assert not det.found, (seed, det.score)


def test_far_range_realistic_never_confidently_wrong():
    # A rim of 7-9 px has few edge points, and its fit's errors run along whole arcs (dropouts
    # beside the shadow): up to 3.7 mm at 1.0 m and 4.5 mm at 1.2 m from the rim alone. The
    # centre from the hole's area (vision/hole_region.py): 1.94 / 1.62 mm at worst.
    arts = replace(D435_ARTIFACTS, invalid_patches_per_frame=0.0)
    for dist, x, b in ((1.0, 0.1875, 1.0), (1.2, 0.0, 0.0)):
        scene = wall_ahead(dist, holes=(Hole(x * dist, 0.0, 0.02),), b_deg=b)
        confident = 0
        for seed in range(20):
            frame = shot(scene, seed=seed, artifacts=arts)
            det = detect(frame)
            if det.found and det.score >= MIN_QUALITY:
                confident += 1
                centre_mm, axis_deg = errors(det, frame.t_cam_hole)
                assert centre_mm < 2.0 and axis_deg < 1.0, (dist, seed, centre_mm)
        assert confident >= 15


def test_a_small_rim_far_away_is_found_as_often_as_its_centre_is_known():
    # A 10 mm hole at 1.2 m is 3.5 px in radius, and its centre is known to about 0.9 mm
    # (median error): the rim fit's and the area fit's sigmas were twice their errors there
    # (vision/cross_check.py), and 9 of these 20 frames were confident; no more wrong for it.
    arts = replace(D435_ARTIFACTS, invalid_patches_per_frame=0.0)
    scene = wall_ahead(1.2, holes=(Hole(0.0, 0.0, 0.01),))
    params = DetectorParams(expected_radius_m=0.01)
    centres = []
    for seed in range(20):
        frame = shot(scene, seed=seed, artifacts=arts)
        det = detect(frame, params=params)
        if det.found and det.score >= MIN_QUALITY:
            centres.append(errors(det, frame.t_cam_hole)[0])
    assert len(centres) >= 14
    assert max(centres) < 5.0 and np.median(centres) < 1.5


def test_a_small_far_rim_with_its_mixed_pixels_cleared_is_never_a_hole():
    # With nothing behind, a rim's only depth edge is its mixed pixels (the wall to 6 cm behind
    # it). The same frames of a 3.5 px rim (10 mm at 1.2 m) with those cleared are a round blob
    # of no depth in the wall: never a hole. (Session 9 found more of these frames by counting
    # the deeper pixels in the band as the edge, 7 of 12; with an invalid patch's honest border
    # outliers that evidence also passed hole-sized blobs, and the signed-rank test that refuses
    # them finds 1 of 12: docs/vision.md, seventh wave, honest invalid patches.)
    arts = replace(D435_ARTIFACTS, invalid_patches_per_frame=0.0)
    scene = wall_ahead(1.2, holes=(Hole(0.0, 0.0, 0.01),), b_deg=20.0, back_wall_m=None)
    params = DetectorParams(expected_radius_m=0.01)
    for seed in range(12):
        frame = shot(scene, seed=seed, artifacts=arts)
        # The wall's depth along each pixel's ray (the hole's frame holds the wall's plane).
        k, t = frame.intrinsics, frame.t_cam_hole
        v, u = np.mgrid[0 : k.height, 0 : k.width]
        rays = np.stack(((u - k.ppx) / k.fx, (v - k.ppy) / k.fy, np.ones(u.shape)), axis=-1)
        z_wall = float(t[:3, 2] @ t[:3, 3]) / (rays @ t[:3, 2])
        z = frame.depth * frame.depth_units_m
        near = np.hypot(u - (k.fx * t[0, 3] / t[2, 3] + k.ppx), v - k.ppy) < 12
        blob = np.where(near & (np.abs(z - z_wall) > 0.015), 0, frame.depth).astype(
            frame.depth.dtype
        )
        cleared = detect(replace(frame, depth=blob), params=params)
        assert not cleared.found, (seed, cleared.score)


def test_the_bore_term_fades_in_with_the_view_without_a_step():
    # The bore's pull is fitted at any obliquity the local plane's normal can tell (its prior's
    # mean and spread, 20 mm·tan of the view, fade it in): main's code left it out below 3°
    # (tan 0.05), where a wall of 20 mm still pulls the far side in by up to 1 mm, and fitted it
    # free just above.
    normal = np.array([0.0, 0.0, 1.0])
    e1, e2 = _plane_axes(normal)
    for deg in (0.5, 2.0, 2.9, 3.1):
        mid = np.array([0.6 * math.tan(math.radians(deg)), 0.0, 0.6])
        far, tan_view = _bore_side(normal, mid, e1, e2)
        assert tan_view == pytest.approx(math.tan(math.radians(deg)))
        # The far side: the way the line of sight runs on along the wall (camera +x here).
        lateral = np.array([mid @ e1, mid @ e2])
        assert far is not None and far @ lateral > 0.99 * np.linalg.norm(lateral)
    assert _bore_side(normal, np.array([0.0, 0.0, 0.6]), e1, e2)[0] is None  # head-on


def test_rim_residuals_in_runs_count_as_fewer_points():
    # A stretch of mixed pixels or a dropout's edge moves a whole arc of rim points off the
    # circle together (1.2 m, seed 5 of the test above: runs of 5-10 like-signed residuals, the
    # rim fit 3.8 mm off at a predicted 0.2 px): such a rim is worth a few independent points,
    # not its 53, and its centre's sigma grows by sqrt(n / n_eff).
    rng = np.random.default_rng(1)
    ang = np.linspace(-np.pi, np.pi, 60, endpoint=False)
    runs = np.repeat(rng.choice([-1.0, 1.0], 10), 6) + 0.1 * rng.normal(size=60)
    order = rng.permutation(60)  # in any order: neighbours are neighbours around the rim
    assert _effective_points(runs[order], ang[order]) < 15
    assert _effective_points(rng.normal(size=60), ang) > 30
    assert _effective_points(np.tile([1.0, -1.0], 30), ang) == 60
    assert _effective_points(np.zeros(60), ang) == 60
    assert _effective_points(np.ones(2), ang[:2]) == 2


def test_the_mixed_pixel_band_does_not_move_the_rim_out():
    # Realistic mixed pixels at 0.6 m (the frame tests/commands/test_detect.py uses): the wall's
    # boundary alone lies outside the rim (radius 22.3 mm on the first frame); fitted together
    # with the interior's boundary (vision/rim_sides.py) the rim is back at 20 mm.
    scene = wall_ahead(0.6, holes=(Hole(0.03, -0.02, 0.02),))
    cam = SyntheticD435(artifacts=D435_ARTIFACTS, seed=4)
    dets = [(detect(f), f) for f in (cam.render(scene, np.eye(4)) for _ in range(12))]
    used = [(d, f) for d, f in dets if d.found and d.score >= MIN_QUALITY]
    assert len(used) >= 11
    assert np.median([d.radius_m for d, _ in used]) == pytest.approx(0.02, abs=0.0003)
    assert np.median([errors(d, f.t_cam_hole)[0] for d, f in used]) < 1.0
    with pytest.raises(ValueError, match="wall_votes"):
        DetectorParams(wall_votes=0)


def test_ideal_image_is_near_exact():
    frame = shot(
        wall_ahead(0.6, holes=(Hole(0.04, -0.03, 0.02),), thickness_m=0.0), artifacts=IDEAL
    )
    det = detect(frame)
    centre_mm, axis_deg = errors(det, frame.t_cam_hole)
    assert centre_mm < 0.3 and axis_deg < 0.02


def test_camera_moved_not_the_wall():
    # The same geometry seen from a moved camera gives the same relative pose.
    scene = wall_ahead(0.6)
    t_world_cam = make_transform(abc_to_matrix(0.0, 6.0, 0.0), (0.05, 0.0, 0.0))
    frame = shot(scene, seed=3, artifacts=NO_PATCHES, t_world_cam=t_world_cam)
    ref = t_world_cam[:3, :3].T @ np.array(CAMERA_DOWN)
    det = detect_hole(frame.depth, frame.intrinsics, ref)
    assert det.found
    assert errors(det, frame.t_cam_hole)[0] < 1.0
    assert angle_between_deg(det.t_cam_hole[:3, 0], frame.t_cam_hole[:3, 0]) < 0.3


def test_speckle_at_the_minimum_range_is_refused_quickly():
    # A wall at the D435's limit (MinZ = f·B/126, 0.169 m) drops half its pixels one by one (the
    # noise puts half of them nearer), speckle more: ~1200 hole-sized regions. Only the largest
    # are fitted (it once took 4–5 s a frame to fit them all).
    frame = shot(wall_ahead(SyntheticD435(artifacts=IDEAL).min_range_m), seed=1)
    assert (frame.depth == 0).mean() > 0.4
    t0 = time.perf_counter()
    det = detect(frame)
    assert time.perf_counter() - t0 < 1.0
    if det.found:  # if the hole is found among the speckle, it is found right
        assert errors(det, frame.t_cam_hole)[0] < 2.0


def test_the_tracked_crops_rays_are_the_frames_sliced():
    # The tracked region's rays are taken from the frame's (cached, read-only), not rebuilt from
    # its crop intrinsics: they must be the crop's own to the last bit, wherever the crop lies.
    rng = np.random.default_rng(5)
    for _ in range(20):
        intr = replace(
            D435_848X480,
            fx=rng.uniform(380.0, 650.0),
            fy=rng.uniform(380.0, 650.0),
            ppx=rng.uniform(400.0, 450.0),
            ppy=rng.uniform(220.0, 260.0),
        )
        xn, yn = _rays(intr)
        assert not xn.flags.writeable and not yn.flags.writeable
        for u0, v0 in rng.integers(0, (700, 380), (30, 2)).tolist():
            u1, v1 = u0 + 100, v0 + 90
            crop = Intrinsics(u1 - u0, v1 - v0, intr.fx, intr.fy, intr.ppx - u0, intr.ppy - v0)
            cx, cy = crop.ray_coordinates(np.float32)
            assert np.array_equal(xn[u0:u1], cx) and np.array_equal(yn[v0:v1], cy)
