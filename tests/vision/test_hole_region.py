import numpy as np
import pytest

from fvs_rsi.vision.hole_region import region_circle, stereo_shadow
from fvs_rsi.vision.small_solve import lstsq_small


def _grid(half: int = 14) -> np.ndarray:
    g = np.mgrid[-half : half + 1, -half : half + 1].reshape(2, -1).T
    return g.astype(float)


@pytest.mark.parametrize("seed", range(6))
def test_region_circle_finds_a_sampled_disc_to_a_fraction_of_a_pixel(seed):
    # Votes at pixel centres (footprint 1) of a disc of 8.4 px off the grid: the centre from the
    # whole area, not the one edge pixel per row a rim fit has.
    rng = np.random.default_rng(seed)
    c0 = rng.uniform(-0.5, 0.5, 2)
    q = _grid()
    deep = np.hypot(*(q - c0).T) < 8.4
    dx, dy, r, _ = region_circle(q, deep, 8.4, 1.0, None, 0.0)
    assert np.hypot(dx - c0[0], dy - c0[1]) < 0.1
    assert r == pytest.approx(8.4, abs=0.3)


def test_region_circle_leaves_the_bore_out_of_the_centre():
    # Seen obliquely the bore cuts s off the far side (+x here): with s given, the front disc's
    # centre, not the cut one's.
    q = _grid()
    far = np.array([1.0, 0.0])
    rho = np.hypot(q[:, 0], q[:, 1])
    pull = 1.5 * np.maximum(q[:, 0] / np.maximum(rho, 1e-9), 0.0)
    deep = rho < 8.4 - pull
    dx, dy, _, _ = region_circle(q, deep, 8.4, 1.0, far, 1.5)
    assert abs(dx) < 0.15 and abs(dy) < 0.1
    dx_blind, _, _, _ = region_circle(q, deep, 8.4, 1.0, None, 0.0)
    assert dx_blind < -0.5  # without the bore the centre slips to the near side


def test_region_circle_says_how_well_the_votes_pin_the_centre():
    # A surface behind: every pixel inside the rim votes "hole". Nothing behind: only the rim's
    # mixed pixels do (a third of a 2 px band here), and a dropout arc (a quarter) gives no
    # votes at all: the disc is freer to slide, and its sigma must say so.
    rng = np.random.default_rng(3)
    q = _grid()
    rho = np.hypot(q[:, 0], q[:, 1])
    full = region_circle(q, rho < 8.4, 8.4, 1.0, None, 0.0)
    band = (rho < 8.4) & (rho > 6.4) & (rng.uniform(size=len(q)) < 0.33)
    wall = rho >= 8.4
    votes = band | wall
    sparse = region_circle(q[votes], band[votes], 8.4, 1.0, None, 0.0)
    arc = votes & ~((q[:, 0] > 0) & (np.abs(q[:, 1]) < q[:, 0]))  # no votes on a quarter
    hidden = region_circle(q[arc], band[arc], 8.4, 1.0, None, 0.0)
    assert 0.0 < full.sigma_m < sparse.sigma_m < hidden.sigma_m
    assert full.sigma_m < 0.15  # hundreds of votes: about a tenth of a pixel


def test_region_circle_needs_votes_both_ways():
    q = _grid()
    assert region_circle(q, np.ones(len(q), dtype=bool), 8.4, 1.0, None, 0.0) is None
    assert region_circle(q[:10], np.arange(10) < 5, 8.4, 1.0, None, 0.0) is None


def test_stereo_shadow_is_the_strip_right_of_what_is_behind():
    # Wall w = 1 (1 m), behind w = 0.5 (2 m), f·B = 4 px·m: the strip is 4·0.5 = 2 px (+0.5).
    w_wall = np.ones((3, 12))
    w_roi = np.ones((3, 12))
    w_roi[:, 2:6] = 0.5  # the surface behind
    w_roi[:, 6:9] = 0.0  # no depth: 2 px of shadow, then a rim dropout on the wall's side
    w_roi[1, 7] = 0.9  # a mixed pixel in the strip: shadow all the same
    w_roi[0, 6] = 1.0  # a lone one at the wall's depth: it does not end the strip
    deep = w_roi == 0.5
    shadow = stereo_shadow(deep, w_roi, w_wall, 4.0, w_roi == 1.0)
    assert shadow[:, 6:8].all()
    assert not shadow[:, 8:].any() and not shadow[:, :6].any()
    # A strip that started late (its first pixel a mixed one, deep): the wall from column 7
    # ends it there, though column 7 is within its width.
    late = w_roi.copy()
    late[2, 5:7] = (0.5, 0.0)
    late[2, 7:] = 1.0
    shadow = stereo_shadow(late == 0.5, late, w_wall, 4.0, late == 1.0)
    assert shadow[2, 6] and not shadow[2, 7:].any()
    # A lone deep pixel (a mixed one on the wall) starts no strip.
    lone = np.zeros_like(deep)
    lone[0, 3] = True
    assert not stereo_shadow(lone, w_roi, w_wall, 4.0, w_roi == 1.0).any()
    # No shadow where the strip has depth (a camera without it): the wall is not made hole.
    seen = np.where(w_roi == 0.0, 1.0, w_roi)
    assert not stereo_shadow(seen == 0.5, seen, w_wall, 4.0, seen == 1.0).any()


def _region_straightforward(q, deep, radius_m, footprint_m, far_dir, bore_m):
    """region_circle as first written: what the faster one must give bit for bit."""
    rho0 = np.hypot(q[:, 0], q[:, 1])
    near = np.abs(rho0 - radius_m) < 4.0 * footprint_m
    q, y = q[near], deep[near].astype(np.float64)
    if q.shape[0] < 20 or y.min() == y.max():
        return None
    far = np.zeros(2) if far_dir is None else np.asarray(far_dir, dtype=np.float64)
    c = np.array([0.0, 0.0, radius_m])
    f = footprint_m
    for _ in range(12):
        d = q - c[:2]
        rho = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
        pull = bore_m * np.maximum((d @ far) / rho, 0.0)
        cov = 1.0 / (1.0 + np.exp(-np.clip((c[2] - pull - rho) / f, -30.0, 30.0)))
        g = cov * (1.0 - cov) / f
        jac = np.column_stack((g * d[:, 0] / rho, g * d[:, 1] / rho, g))
        step = lstsq_small(jac, y - cov)
        step *= min(1.0, f / max(float(np.linalg.norm(step)), 1e-12))
        c += step
        if float(np.linalg.norm(step)) < 0.01 * f:
            break
    return float(c[0]), float(c[1]), float(c[2])


@pytest.mark.parametrize("seed", range(20))
def test_region_circle_is_bit_for_bit_the_straightforward_fit(seed):
    # Noisy votes of a disc off the rim fit's centre (steps beyond a footprint at first), head-on
    # and with a bore (its pull 0 too), in metres as the detector passes them.
    rng = np.random.default_rng(seed)
    c0 = rng.uniform(-2.0, 2.0, 2)
    q = _grid(18) * 0.001
    pull = 0.0015 * np.maximum(np.cos(np.arctan2(q[:, 1], q[:, 0]) - seed), 0.0)
    deep = (np.hypot(*(q - c0 * 0.001).T) < 0.0084 - pull) ^ (rng.uniform(size=len(q)) < 0.05)
    far = np.array([np.cos(seed), np.sin(seed)])
    for far_dir, bore_m in ((None, 0.0), (far, 0.0015), (far, 0.0)):
        args = (q, deep, 0.0084, 0.001, far_dir, bore_m)
        fit = region_circle(*args)  # (dx, dy, radius) and the centre's sigma, issue 11's doubt
        assert fit is not None and fit[:3] == _region_straightforward(*args)


def _shadow_straightforward(deep, w_roi, w_wall, fb_px_m, wall):
    """stereo_shadow pixel by pixel: each row scanned for the last pixel of the surface behind
    (a run of two deep pixels, or a deep one at the row's start), the strip's width from its
    depth, the dark share counted, and ended at the next run of two wall pixels."""
    h, w = deep.shape
    out = np.zeros((h, w), dtype=bool)
    for i in range(h):
        none = np.cumsum(w_roi[i] == 0.0)
        last = -1
        for j in range(w):
            if deep[i, j] and (j == 0 or deep[i, j - 1]):
                last = j
            start = max(last, 0)
            width = fb_px_m * (w_wall[i, j] - w_roi[i, start]) + 0.5  # float32, as the arrays
            end = min(last + int(width), w - 1)  # (negative: from the row's end, not used)
            dark = none[end] - none[start] >= max(width / 3.0, 1.0)
            wall_again = any(
                wall[i, c] and wall[i, c + 1] for c in range(start + 1, min(j, w - 2) + 1)
            )
            out[i, j] = last >= 0 and not deep[i, j] and j - last <= width and dark
            out[i, j] &= not wall_again
    return out


@pytest.mark.parametrize("seed", range(10))
def test_stereo_shadow_is_the_straightforward_one(seed):
    # Random walls (w 1-3 /m) with a hole's surface behind, dropouts, and some "deep" pixels in
    # front of the wall (a negative strip width: its end a column before the row's start).
    rng = np.random.default_rng(seed)
    h, w = rng.integers(5, 60, 2)
    w_wall = np.full((h, w), rng.uniform(1.0, 3.0), dtype=np.float32)
    w_roi = w_wall * rng.uniform(0.5, 1.05, (h, w)).astype(np.float32)
    w_roi[rng.uniform(size=(h, w)) < 0.2] = 0.0
    deep = (w_roi > 0.0) & ((w_roi < 0.9 * w_wall) | (rng.uniform(size=(h, w)) < 0.1))
    wall = (w_roi > 0.0) & ~deep & (w_roi > 0.95 * w_wall)
    args = (deep, w_roi, w_wall, float(rng.uniform(1.0, 25.0)), wall)
    assert np.array_equal(stereo_shadow(*args), _shadow_straightforward(*args))
