import numpy as np
import pytest

from fvs_rsi.pose import abc_to_matrix, angle_between_deg, make_transform
from sim.d435 import BASELINE_M, IDEAL, DepthArtifacts, SyntheticD435
from sim.scene import Hole, Scene, Sphere

DOWN = (0.0, 1.0, 0.0)
FX = 425.0
ONE_HOLE = (Hole(0.0, 0.0, 0.02),)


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
    assert not render(wall(0.25, back_wall_m=None)).depth.any()
    assert not render(wall(3.2, back_wall_m=None)).depth.any()


def test_noise_follows_z_squared():
    # σ_z = z²·σ_d/(f·B): 3.76 mm at 1 m, 0.94 mm at 0.5 m.
    arts = DepthArtifacts(0.08, 0.0, 0.0, stereo_occlusion=False)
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
    arts = DepthArtifacts(0.0, 0.0, 0.0, stereo_occlusion=True)
    frame = render(wall(0.5, holes=()), artifacts=arts)
    band = FX * BASELINE_M / 0.5  # 42.5 px
    assert not frame.depth[:, :42].any()
    assert frame.depth[:, 44:].all()
    assert band == pytest.approx(42.5)


def test_shadow_inside_the_right_rim():
    # Wall at 0.6 m, back wall at 1.1 m: the right imager misses f·B·(1/0.6 − 1/1.1) = 16.1 px
    # of the background just inside the hole's right rim (the foreground's left edge).
    arts = DepthArtifacts(0.0, 0.0, 0.0, stereo_occlusion=True)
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


def test_flying_pixels_at_the_rim():
    arts = DepthArtifacts(0.0, 1.0, 0.0, stereo_occlusion=False)
    d = render(wall(0.6, thickness_m=0.0), artifacts=arts).depth
    mixed = (d > 620) & (d < 1080)
    assert 20 < np.count_nonzero(mixed) < 300


def test_invalid_patches_and_rim_clear():
    arts = DepthArtifacts(0.0, 0.0, 8.0, stereo_occlusion=False)
    frames = [render(wall(0.6), artifacts=arts, seed=s) for s in range(6)]
    for f in frames:
        zeros = np.count_nonzero(f.depth[:, :] == 0)
        assert zeros > 0
    assert all(f.hole_visible for f in frames)
    clean = render(wall(0.6))
    assert clean.hole_visible and clean.rim_clear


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
