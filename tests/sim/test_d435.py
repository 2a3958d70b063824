from dataclasses import replace

import numpy as np
import pytest
from scipy import ndimage

from fvs_rsi.config import SyntheticVisionConfig
from fvs_rsi.pose import abc_to_matrix, angle_between_deg, make_transform
from fvs_rsi.vision.intrinsics import nominal_d435
from sim.d435 import BASELINE_M, IDEAL, DepthArtifacts, SyntheticD435, artifacts_from_config
from sim.scene import Hole, Scene, Sphere

DOWN = (0.0, 1.0, 0.0)
FX = 425.0
ONE_HOLE = (Hole(0.0, 0.0, 0.02),)
NOISE_ONLY = replace(IDEAL, subpixel_rms_px=0.08)
OCCLUSION_ONLY = replace(IDEAL, stereo_occlusion=True)


def wall(dist_m: float, holes=ONE_HOLE, b_deg: float = 0.0, **kw) -> Scene:
    t = make_transform(abc_to_matrix(0.0, b_deg, 0.0), (0.0, 0.0, dist_m))
    return Scene(t_world_wall=t, holes=holes, reference_dir_world=DOWN, **kw)


def render(scene: Scene, artifacts=IDEAL, seed: int = 0, pose=None):
    return SyntheticD435(artifacts=artifacts, seed=seed).render(
        scene, np.eye(4) if pose is None else pose
    )


def test_head_on_wall_depth_and_hole():
    frame = render(wall(0.6, back_wall_m=0.5, thickness_m=0.0))
    d = frame.depth
    assert d.dtype == np.uint16 and d.shape == (480, 848) and frame.depth_units_m == 0.001
    assert d[50, 50] == 600 and d[240, 424] == 1100  # wall; back wall through the hole
    # The hole's image: a disc of radius f·r/z = 425·0.02/0.6 = 14.2 px.
    through = np.count_nonzero(d[200:280, 380:470] == 1100)
    assert through == pytest.approx(np.pi * 14.17**2, rel=0.05)


def test_truth_follows_the_hole_frame_convention():
    frame = render(wall(0.8, b_deg=20.0, holes=(Hole(0.1, 0.05, 0.02),)))
    t = frame.t_cam_hole
    r = t[:3, :3]
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    assert r[2, 2] > 0.0  # z into the wall, away from the camera
    z = r[:, 2]
    down = np.array(DOWN)
    assert angle_between_deg(r[:, 0], down - (down @ z) * z) < 1e-9
    expected = abc_to_matrix(0.0, 20.0, 0.0) @ np.array([0.1, 0.05, 0.0]) + (0, 0, 0.8)
    np.testing.assert_allclose(t[:3, 3], expected, atol=1e-12)


def test_out_of_range_is_zero():
    assert not render(wall(0.16, holes=())).depth.any()  # nearer than MinZ, 0.169 m
    assert not render(wall(3.2, back_wall_m=None)).depth.any()
    # The override: a camera told 0.3 m reports nothing at 0.25 m.
    near = SyntheticD435(artifacts=IDEAL, min_range_m=0.3).render(wall(0.25, holes=()), np.eye(4))
    assert not near.depth.any()


# A D435's nearest depth: f·B over the 126 px disparity search (425·0.05/126 = 0.1687 m).
MIN_Z_M = FX * BASELINE_M / 126


def test_the_nearest_depth_is_the_d435_min_z():
    assert SyntheticD435().min_range_m == pytest.approx(MIN_Z_M)
    vga = nominal_d435(640, 480)  # fx = 384 px: 0.152 m
    assert SyntheticD435(intrinsics=vga).min_range_m == pytest.approx(384 * 0.05 / 126)
    assert SyntheticD435(disparity_search_px=63).min_range_m == pytest.approx(2 * MIN_Z_M)
    assert render(wall(0.2, holes=())).depth[240, 424] == 200
    assert render(wall(0.17, holes=())).depth[240, 424] == 170
    # A wall turned 60° about y from 0.2 m: its image-right part lies nearer than MinZ, and no
    # pixel reads nearer, with every artifact on (noise, speckle, patches and their borders).
    d = render(wall(0.2, holes=(), b_deg=60.0), artifacts=DepthArtifacts(), seed=2).depth
    z = d[d > 0]
    assert z.size > 0.2 * d.size and z.min() >= round(MIN_Z_M * 1000)
    assert np.count_nonzero(z < 180) > 100  # ... down to it
    assert not d[:, 560:].any()


def test_a_patch_border_in_front_of_a_near_wall_is_reported():
    # A wall at 0.3 m: d = f·B/z = 70.8 px, so a ±(0.5-3) px error puts a border outlier at
    # 288-298 mm in front or 302-313 mm behind. Both are within a D435's range (0.169 m).
    arts = replace(IDEAL, invalid_patches_per_frame=8.0, patch_edge_outlier_share=1.0)
    d = np.concatenate(
        [render(wall(0.3, holes=()), artifacts=arts, seed=s).depth.ravel() for s in range(4)]
    ).astype(int)
    front, behind = d[(d > 0) & (d < 300)], d[d > 300]
    assert front.size > 100 and behind.size > 100
    assert 0.8 < front.size / behind.size < 1.25
    assert front.min() >= 287 and behind.max() <= 314


def test_left_band_and_wall_shadow_of_a_near_wall():
    # At 0.2 m the left band is f·B/z = 106 px wide (beyond the 72 px it could be at 0.3 m).
    near = render(wall(0.2, holes=()), artifacts=OCCLUSION_ONLY).depth
    assert not near[:, :105].any() and near[:, 108:].all()
    # A 0.1 m wide wall at 0.2 m, a back wall 0.5 m behind it: the right imager misses
    # f·B·(1/0.2 − 1/0.7) = 75.9 px of the back wall left of the wall's left edge (u = 318).
    scene = wall(0.2, holes=(), width_m=0.1, back_wall_m=0.5, thickness_m=0.0)
    row = render(scene, artifacts=OCCLUSION_ONLY).depth[240].astype(int)
    left_edge = int(np.argmax(row == 200))
    assert left_edge == pytest.approx(318, abs=1)
    # Beyond the left band (f·B/0.7 m = 30.4 px) the back wall, then the shadow to the edge.
    back = np.nonzero(row[:left_edge] == 700)[0]
    assert back.min() == pytest.approx(30.4, abs=1.0)
    assert left_edge - 1 - back.max() == pytest.approx(75.9, abs=1.5)
    assert np.all(row[back.min() : back.max() + 1] == 700)


def test_noise_follows_z_squared():
    # σ_z = z²·σ_d/(f·B): 3.76 mm at 1 m, 0.94 mm at 0.5 m.
    arts = NOISE_ONLY
    for dist, sigma in ((1.0, 3.76e-3), (0.5, 0.94e-3)):
        frame = render(wall(dist, holes=()), artifacts=arts, seed=3)
        err = frame.depth[100:400, 200:700] * 0.001 - dist
        assert np.std(err) == pytest.approx(np.hypot(sigma, 0.001 / np.sqrt(12)), rel=0.05)
        assert abs(np.mean(err)) < 2e-4


def test_same_seed_same_frames_other_seed_other_noise():
    scene = wall(0.7)
    a = [SyntheticD435(seed=5).render(scene, np.eye(4)).depth for _ in range(1)]
    cam = SyntheticD435(seed=5)
    b = cam.render(scene, np.eye(4)).depth
    assert np.array_equal(a[0], b)
    assert not np.array_equal(b, cam.render(scene, np.eye(4)).depth)
    assert not np.array_equal(b, SyntheticD435(seed=6).render(scene, np.eye(4)).depth)


def test_left_band_the_right_imager_cannot_see():
    arts = OCCLUSION_ONLY
    frame = render(wall(0.5, holes=()), artifacts=arts)
    band = FX * BASELINE_M / 0.5  # 42.5 px
    assert not frame.depth[:, :42].any()
    assert frame.depth[:, 44:].all()
    assert band == pytest.approx(42.5)


def test_shadow_inside_the_right_rim():
    # Wall at 0.6 m, back wall at 1.1 m: the right imager misses f·B·(1/0.6 − 1/1.1) = 16.1 px
    # of the background just inside the hole's right rim (the foreground's left edge).
    arts = OCCLUSION_ONLY
    frame = render(wall(0.6, thickness_m=0.0, back_wall_m=0.5), artifacts=arts)
    row = frame.depth[240, 400:450]
    hole = np.nonzero(row != 600)[0]
    seen, hidden = hole[row[hole] == 1100], hole[row[hole] == 0]
    assert hidden.size == pytest.approx(16.1, abs=1.5)
    assert seen.max() < hidden.min()  # the shadow is on the right


def test_bore_of_a_thick_wall_is_seen_obliquely():
    scene = wall(0.6, holes=(Hole(0.25, 0.0, 0.02),), thickness_m=0.02, back_wall_m=None)
    d = render(scene).depth[220:260, 560:640].astype(float) * 0.001
    bore = (d > 0.601) & (d < 0.62)
    assert np.count_nonzero(bore) > 20


def test_flying_pixels_fill_the_edge_band_on_both_sides():
    arts = replace(IDEAL, flying_pixel_share=(1.0, 1.0), flying_band_px=2, flying_beyond_m=0.03)
    ideal = render(wall(0.6, thickness_m=0.0)).depth.astype(float)
    d = render(wall(0.6, thickness_m=0.0), artifacts=arts).depth.astype(float)
    changed = np.abs(d - ideal) > 0.5
    # The rim's image is a circle of 14.2 px at (423.5, 239.5): every changed pixel lies within
    # the 2 px band (plus a pixel of rounding) of it, on both sides.
    vv, uu = np.nonzero(changed)
    off = np.hypot(uu - 423.5, vv - 239.5) - 425.0 * 0.02 / 0.6
    assert np.all(np.abs(off) < 3.5)
    assert np.count_nonzero(off < -1.0) > 30 and np.count_nonzero(off > 1.0) > 30
    # Depths between the wall (600 mm) and the back wall (1100 mm), or up to 30 mm beyond.
    assert np.all((d[changed] >= 569) & (d[changed] <= 1131))
    assert np.count_nonzero(changed) > 0.8 * 2 * np.pi * 14.2 * 4


def rim_bands(arts: DepthArtifacts) -> tuple[np.ndarray, np.ndarray]:
    """Wall at 0.6 m, back wall at 1.1 m: the wall's side of the edge band (2 px) at the left
    and at the right rim, rows about the centre (mm)."""
    d = render(wall(0.6, thickness_m=0.0, back_wall_m=0.5), artifacts=arts).depth
    rows = slice(235, 245)
    rim_px = FX * 0.02 / 0.6  # 14.2 px about column 423.5
    left = d[rows, round(423.5 - rim_px) - 2 : round(423.5 - rim_px)].astype(float)
    right = d[rows, round(423.5 + rim_px) + 1 : round(423.5 + rim_px) + 3].astype(float)
    return left, right


@pytest.mark.parametrize("across", [False, True])
def test_mixed_pixels_beside_the_stereo_shadow(across):
    # The shadow inside the right rim is 16 px wide, so the edge band (2 px) of the wall at the
    # right rim has only the wall and no depth in reach. The left imager sees the back wall
    # there all the same: with mixed_across_shadow the mixed pixels on both sides of the rim
    # span the wall to the back wall, as at the left rim (the reference's "between the two
    # surfaces"); without, at the right rim only the wall's depth −30 to +60 mm (the band's
    # beyond, twice over where one side has no depth).
    arts = replace(
        OCCLUSION_ONLY,
        flying_pixel_share=(1.0, 1.0),
        flying_beyond_m=0.03,
        mixed_across_shadow=across,
    )
    left, right = rim_bands(arts)
    assert np.count_nonzero(left > 700) > 5  # the left rim's wall side: well behind the wall
    if across:
        assert np.count_nonzero(right > 700) > 5 and right.max() <= 1131
    else:
        assert right.max() <= 661


def test_the_default_camera_is_honest_at_the_image_right_rim():
    # The realistic default (docs/vision.md, sixth wave): neither rim is kinder than the other,
    # the mixed pixels at the image-right rim reach the back wall as those at the left do.
    arts = replace(
        DepthArtifacts(),
        flying_pixel_share=(1.0, 1.0),
        rim_dropout_max=0.0,
        invalid_patches_per_frame=0.0,
    )
    left, right = rim_bands(arts)
    assert np.count_nonzero(left > 700) > 5 and np.count_nonzero(right > 700) > 5


@pytest.mark.parametrize("occlusion", [True, False])
def test_stereo_occlusion_key_reaches_the_image(occlusion):
    # [vision.synthetic] stereo_occlusion: the band at the image's left edge, f·B/z = 35 px at
    # 0.6 m, has no depth with it and the wall's depth without.
    syn = SyntheticVisionConfig(stereo_occlusion=occlusion, flying_pixel_share=(0.0, 0.0))
    arts = replace(artifacts_from_config(syn), subpixel_rms_px=0.0, invalid_patches_per_frame=0.0)
    d = render(wall(0.6, back_wall_m=0.5, thickness_m=0.0), arts).depth
    band = d[200:280, 0:30]
    if occlusion:
        assert not band.any()
    else:
        assert (band == 600).all()


def test_mixed_across_shadow_key_reaches_the_image():
    # The config's key, not only the dataclass's: off, the image-right rim's mixed pixels stay
    # within the wall's depth + beyond (the one-sided camera); on, they reach the back wall.
    for across in (True, False):
        syn = SyntheticVisionConfig(mixed_across_shadow=across, flying_pixel_share=(1.0, 1.0))
        arts = replace(
            artifacts_from_config(syn),
            subpixel_rms_px=0.0,
            rim_dropout_max=0.0,
            invalid_patches_per_frame=0.0,
        )
        _, right = rim_bands(arts)
        assert bool(np.count_nonzero(right > 700) > 5) is across


def test_flying_pixel_share_is_drawn_per_frame():
    arts = replace(IDEAL, flying_pixel_share=(0.1, 0.5))
    ideal = render(wall(0.6, thickness_m=0.0)).depth
    cam = SyntheticD435(artifacts=arts, seed=4)
    counts = [
        np.count_nonzero(cam.render(wall(0.6, thickness_m=0.0), np.eye(4)).depth != ideal)
        for _ in range(12)
    ]
    assert max(counts) > 2 * min(counts) > 0


def test_rim_dropout_takes_at_most_its_share_mostly_on_the_left():
    arts = replace(IDEAL, rim_dropout_max=0.25)
    ideal = render(wall(0.6, back_wall_m=0.5, thickness_m=0.0)).depth
    cam = SyntheticD435(artifacts=arts, seed=5)
    left = 0
    for _ in range(20):
        d = cam.render(wall(0.6, back_wall_m=0.5, thickness_m=0.0), np.eye(4)).depth
        lost = (d == 0) & (ideal > 0)
        vv, uu = np.nonzero(lost)
        if vv.size == 0:
            continue
        ang = np.arctan2(vv - 239.5, uu - 423.5)
        bins = np.unique(((ang + np.pi) / (2 * np.pi) * 36).astype(int))
        assert bins.size <= 0.25 * 36 + 2  # at most a quarter of the rim (+ the arc's ends)
        left += np.mean(np.cos(ang)) < -0.7
    assert left >= 5  # about half the arcs are centred on the left side


def test_close_range_speckle():
    arts = replace(IDEAL, close_speckle_max=0.15)
    near = render(wall(0.31, holes=()), artifacts=arts, seed=1).depth
    far = render(wall(0.6, holes=()), artifacts=arts, seed=1).depth
    assert 0.08 < np.mean(near == 0) < 0.2
    assert not np.any(far == 0)


def test_tilted_back_wall_seen_through_the_hole():
    scene = wall(0.6, holes=(Hole(0.0, 0.0, 0.05),), thickness_m=0.0, back_wall_tilt_deg=30.0)
    d = render(scene).depth.astype(float)
    top, bottom = d[240 - 20, 424], d[240 + 20, 424]
    # The back plane through (0, 0, 0.5) turned 30° about the wall's x: its depth runs with y.
    assert abs(top - bottom) > 10 and min(top, bottom) > 0


def test_artifacts_from_config():
    syn = SyntheticVisionConfig(
        flying_pixel_share=(0.1, 0.5), flying_band_px=3, rim_dropout_max=0.1
    )
    arts = artifacts_from_config(syn)
    assert arts.flying_band_px == 3 and arts.rim_dropout_max == 0.1 and arts.flying
    edge = artifacts_from_config(SyntheticVisionConfig(patch_edge_outlier_share=0.4))
    assert edge.patch_edge_outlier_share == 0.4
    with pytest.raises(ValueError, match="patch_edge_outlier_share"):
        DepthArtifacts(patch_edge_outlier_share=1.5)
    assert artifacts_from_config(SyntheticVisionConfig(noise=False)) == IDEAL
    # The defaults of the config are the camera's (REALISTIC), the honest camera included.
    assert artifacts_from_config(SyntheticVisionConfig()) == DepthArtifacts()
    kinder = SyntheticVisionConfig(
        subpixel_rms_px=0.2, stereo_occlusion=False, mixed_across_shadow=False
    )
    arts = artifacts_from_config(kinder)
    assert arts.subpixel_rms_px == 0.2 and not arts.stereo_occlusion
    assert not arts.mixed_across_shadow
    with pytest.raises(ValueError):
        DepthArtifacts(flying_pixel_share=(0.5, 0.1))
    with pytest.raises(ValueError, match="flying_pixel_share"):
        SyntheticVisionConfig(flying_pixel_share=(0.5, 0.1))


def test_invalid_patches_and_rim_clear():
    arts = replace(IDEAL, invalid_patches_per_frame=8.0)
    frames = [render(wall(0.6), artifacts=arts, seed=s) for s in range(6)]
    for f in frames:
        zeros = np.count_nonzero(f.depth[:, :] == 0)
        assert zeros > 0
    assert all(f.hole_visible for f in frames)
    clean = render(wall(0.6))
    assert clean.hole_visible and clean.rim_clear


def patch_frames(share: float, seed: int = 3, noise: bool = False) -> np.ndarray:
    base = DepthArtifacts() if noise else IDEAL
    arts = replace(base, invalid_patches_per_frame=8.0, patch_edge_outlier_share=share)
    return render(wall(1.0, holes=()), artifacts=arts, seed=seed).depth


def test_invalid_patch_border_keeps_wrong_disparities_in_front_and_behind():
    # A wall at 1 m, no noise: f·B/z = 21.25 px, so a ±(0.5-3) px disparity error puts a pixel
    # 23-124 mm in front of the wall or 24-164 mm behind it, and only beside a patch.
    clean = patch_frames(0.0)
    assert set(np.unique(clean)) == {0, 1000}
    d = patch_frames(1.0).astype(int)
    odd = (d != 0) & (d != 1000)
    front, behind = d[odd & (d < 1000)], d[odd & (d > 1000)]
    assert front.size > 20 and behind.size > 20
    assert front.min() >= 875 and front.max() <= 978
    assert behind.min() >= 1023 and behind.max() <= 1165
    # Each is on a patch's border: a pixel without depth within 2 px.
    near_none = ndimage.binary_dilation(d == 0, structure=np.ones((5, 5), bool))
    assert np.all(near_none[odd])
    assert np.array_equal(d == 0, clean == 0)  # the patches themselves are the same


def test_patch_edge_outlier_share_is_the_share_of_the_border():
    # The outliers have their own random stream: the same patches at every share, so the share
    # of changed pixels is the share of the border's kept pixels (all of them at 1.0).
    changed = {s: np.count_nonzero(patch_frames(s) != patch_frames(0.0)) for s in (0.25, 1.0)}
    assert changed[1.0] > 100
    assert 0.18 < changed[0.25] / changed[1.0] < 0.32
    # With noise on, every other pixel is the frame without outliers, pixel for pixel.
    on, off = patch_frames(0.25, noise=True), patch_frames(0.0, noise=True)
    diff = on != off
    assert 0 < np.count_nonzero(diff) < 0.32 * changed[1.0]
    assert not np.any(diff & (off == 0))


def test_spheres_occlude_the_wall():
    scene = wall(0.8, holes=(), clutter=(Sphere((0.0, 0.0, 0.5), 0.05),))
    d = render(scene).depth
    assert d[240, 424] == pytest.approx(450, abs=1)  # the sphere's front at 0.45 m
    assert d[20, 20] == 800


def test_visibility_of_the_hole():
    assert render(wall(0.6, holes=(Hole(0.2, 0.0, 0.02),))).hole_visible
    assert not render(wall(0.5, holes=(Hole(0.49, 0.0, 0.02),))).hole_visible  # at the border
    assert not render(wall(0.6, holes=(Hole(-0.55, 0.0, 0.02),))).hole_visible  # left band
    behind = make_transform(np.eye(3), (0.0, 0.0, 1.0))
    f = render(wall(0.6), pose=behind)  # camera beyond the wall's front
    assert not f.depth.any() and not f.hole_visible


def test_bad_scene_and_camera():
    with pytest.raises(ValueError):
        Scene(t_world_wall=np.eye(3))
    with pytest.raises(ValueError):
        Scene(t_world_wall=np.eye(4), back_wall_m=0.005, thickness_m=0.01)
    with pytest.raises(ValueError):
        SyntheticD435(min_range_m=2.0, max_range_m=1.0)
    with pytest.raises(ValueError, match="disparity_search_px"):
        SyntheticD435(disparity_search_px=0)
    with pytest.raises(ValueError, match="baseline_m"):
        SyntheticD435(baseline_m=0.0)
