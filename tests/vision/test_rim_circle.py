import math

import numpy as np
import pytest

from fvs_rsi.vision.rim_circle import irls_circle, refine_across_band, robust_circle


def rim(
    rng: np.random.Generator, n: int = 120, dropout_m: float = 0.003
) -> tuple[np.ndarray, np.ndarray]:
    """A 20 mm rim at (1, -2) mm sampled with 0.3 px noise (1 px = 1 mm here), an arc of a
    quarter of it pushed ``dropout_m`` out (a dropout's outer edge, unseen) and ragged
    outliers."""
    ang = np.linspace(-np.pi, np.pi, n, endpoint=False)
    r = 0.02 + rng.normal(0.0, 0.0003, n)
    unseen = np.abs(ang - np.pi / 2) < np.pi / 4
    r[unseen] += dropout_m
    ragged = (np.arange(n) % 9 == 0) & ~unseen
    r[ragged] -= 0.004  # wall-like mixed pixels inside the rim
    q = np.column_stack((0.001 + r * np.cos(ang), -0.002 + r * np.sin(ang)))
    return q, unseen


def test_dropout_edge_and_outliers_do_not_pull_the_circle():
    q, unseen = rim(np.random.default_rng(1))
    circle, inl = robust_circle(q, unseen, 0.001, None, 0.0, np.random.default_rng(0))
    assert circle is not None
    cx, cy, r, s = circle
    assert np.hypot(cx - 0.001, cy + 0.002) < 0.0003 and abs(r - 0.02) < 0.0003
    assert s == 0.0
    assert not inl[unseen].any()  # the dropout's outer edge is no part of the rim


def test_without_knowing_the_unseen_points_a_near_dropout_pulls_the_circle():
    # A dropout edge 1.2 px out lies within the inlier threshold (1.5 px): only its being
    # unseen (it may lie at most 0.75 px outside) keeps it out of the fit.
    q, unseen = rim(np.random.default_rng(1), dropout_m=0.0012)
    told, inl = robust_circle(q, unseen, 0.001, None, 0.0, np.random.default_rng(0))
    blind, _ = robust_circle(q, np.zeros_like(unseen), 0.001, None, 0.0, np.random.default_rng(0))
    assert told is not None and blind is not None
    assert np.count_nonzero(inl[unseen]) < np.count_nonzero(unseen) // 4
    off_told = np.hypot(told[0] - 0.001, told[1] + 0.002)
    assert off_told < 0.0002
    assert np.hypot(blind[0] - 0.001, blind[1] + 0.002) > max(0.0003, 1.5 * off_told)


def test_bore_term_stays_within_its_bounds():
    q, unseen = rim(np.random.default_rng(2))
    far = np.array([1.0, 0.0])
    circle, _ = robust_circle(q, unseen, 0.001, far, 0.002, np.random.default_rng(0))
    assert circle is not None and 0.0 <= circle[3] <= 0.002


def test_an_invalid_patch_joined_to_the_rim_does_not_drop_the_hole():
    # Near range with nothing behind: the rim's edge points are unseen (no depth inside) and an
    # invalid patch of the wall touching the rim joins the hole's region, its outline (unseen,
    # outside the rim) more edge points than the rim has (0.31 m, bench_vision seed 1). That
    # outline does not contradict the circle: the hole is kept, and the circle is the rim's
    # (main's code dropped it: under half of the edge points on the circle).
    rng = np.random.default_rng(5)
    ang = np.linspace(-np.pi, np.pi, 160, endpoint=False)
    keep = np.abs(ang - np.pi) > np.pi / 5  # where the patch joins, the rim is not an edge
    r = 0.027 + rng.normal(0.0, 0.0003, ang.size)
    rim_q = np.column_stack((r * np.cos(ang), r * np.sin(ang)))[keep]
    # The patch: a 25 mm disc centred 45 mm left of the hole, its outline outside the rim.
    pa = np.linspace(-np.pi, np.pi, 200, endpoint=False)
    patch = np.column_stack((-0.045 + 0.025 * np.cos(pa), 0.025 * np.sin(pa)))
    patch = patch[np.hypot(patch[:, 0], patch[:, 1]) > 0.029]
    q = np.concatenate((rim_q, patch))
    unseen = np.ones(len(q), dtype=bool)
    unseen[: len(rim_q) : 8] = False  # a few mixed pixels inside: seen
    assert len(patch) > len(rim_q)  # most edge points are the patch's
    circle, inl = robust_circle(q, unseen, 0.001, None, 0.0, np.random.default_rng(0))
    assert circle is not None
    cx, cy, radius, _ = circle
    assert np.hypot(cx, cy) < 0.0005 and abs(radius - 0.027) < 0.0005
    assert not inl[len(rim_q) :].any()  # the patch's outline is no part of the rim


def test_seen_edge_points_off_the_circle_still_drop_it():
    # The same count of points off the circle, but seen (depth on their hole side): they do
    # contradict it, and no circle carries most of the edge points.
    rng = np.random.default_rng(6)
    ang = np.linspace(-np.pi, np.pi, 60, endpoint=False)
    rim_q = 0.02 * np.column_stack((np.cos(ang), np.sin(ang)))
    q = np.concatenate((rim_q, rng.uniform(-0.06, 0.06, (90, 2))))
    unseen = np.zeros(len(q), dtype=bool)
    assert robust_circle(q, unseen, 0.001, None, 0.0, np.random.default_rng(0))[0] is None


def test_too_few_or_no_circle():
    rng = np.random.default_rng(3)
    assert robust_circle(np.zeros((4, 2)), np.zeros(4, bool), 0.001, None, 0.0, rng)[0] is None
    scatter = rng.uniform(-0.05, 0.05, (80, 2))
    assert robust_circle(scatter, np.zeros(80, bool), 0.001, None, 0.0, rng)[0] is None


def test_refine_across_band_puts_the_rim_between_the_wall_and_the_interior():
    # The wall's boundary 1.5 px outside a 12 px rim, the interior's 1.5 px inside it (mixed
    # pixels on both sides of the edge); the wall alone gives 13.5 px, both give 12.
    rng = np.random.default_rng(4)
    ang = np.linspace(-np.pi, np.pi, 90, endpoint=False)
    centre = np.array([0.003, -0.001])

    def ring(r_px: float) -> np.ndarray:
        r = (r_px + rng.normal(0.0, 0.3, ang.size)) * 0.001
        return centre + np.column_stack((r * np.cos(ang), r * np.sin(ang)))

    wall, inner = ring(13.5), ring(10.5)
    unseen = np.zeros(ang.size, dtype=bool)
    side = np.ones(ang.size, dtype=np.int8)
    start, inl = robust_circle(wall, unseen, 0.001, None, 0.0, np.random.default_rng(0))
    assert start is not None and abs(start[2] - 0.0135) < 0.0002
    (cx, cy, r, _, band), _ = refine_across_band(
        wall, unseen, side, inl, inner, start, None, 0.001, 0.0
    )
    assert abs(r - 0.012) < 0.0002 and abs(band - 0.0015) < 0.0002
    assert np.hypot(cx - centre[0], cy - centre[1]) < 0.0002
    # Without an interior (nothing behind: no depth inside) the start stays, band 0.
    same, _ = refine_across_band(wall, unseen, side, inl, np.zeros((0, 2)), start, None, 0.001, 0.0)
    assert same == (*start, 0.0)


def _irls_straightforward(q, start, far_dir, scale, prior, bore_max_m, side=None):
    """irls_circle as first written (whole arrays, the parameters in one array), with the bore's
    prior (its thickness uniform up to the largest: s mean bore_max_m/2, variance bore_max_m²/12,
    against residuals of one ``scale``): what the faster one must give bit for bit."""
    params = np.array(start, dtype=float)
    band = side if side is not None and len(params) > 4 else None
    if band is not None:
        cols = [2, 4]
        jac = np.column_stack((np.full(len(q), -1.0), -band.astype(np.float64)))
    else:
        cols = [0, 1, 2] + ([3] if far_dir is not None else [])
        jac = np.empty((len(q), len(cols)))
        jac[:, 2] = -1.0
    ridge = 1e-12 * np.eye(len(cols))
    bore_prior = band is None and far_dir is not None and bore_max_m > 0.0
    for _ in range(12):
        dxy = q - params[:2]
        dist = np.hypot(dxy[:, 0], dxy[:, 1])
        d = np.maximum(dist, 1e-12)[:, None]
        u = dxy / d
        res = dist - params[2]
        if band is not None:
            res -= band * params[4]
        if far_dir is not None:
            cos_far = u @ far_dir
            cos_on = np.maximum(cos_far, 0.0)
            res += params[3] * cos_on
        if band is None:
            jac[:, :2] = -u
            if far_dir is not None:
                pull = (params[3] * (cos_far > 0.0))[:, None]
                jac[:, :2] -= pull * (far_dir - cos_far[:, None] * u) / d
                jac[:, 3] = cos_on
        weight = prior * np.minimum(1.0, scale / np.maximum(np.abs(res), 1e-15))
        jw_t = (jac * weight[:, None]).T
        a, g = jw_t @ jac + ridge, jw_t @ res
        if bore_prior:
            w_bore = 12.0 * (scale / bore_max_m) ** 2
            a[3, 3] += w_bore
            g[3] += w_bore * (params[3] - 0.5 * bore_max_m)
        step = np.linalg.solve(a, -g)
        before = params.copy()
        params[cols] += step
        params[3] = min(max(params[3], 0.0), bore_max_m)
        if band is not None:
            params[4] = max(params[4], 0.0)
        change = float(np.abs(params - before).max())
        if not math.isfinite(change) or change < 1e-3 * scale:
            break
    return params


def _bored_rim(
    seed: int, min_points: int
) -> tuple[np.random.Generator, np.ndarray, np.ndarray, np.ndarray]:
    """A 20 mm rim at (1, -2) mm (1 px = 1 mm) of min_points-300 points at random angles, 0.3 px
    noise, a tenth of them ragged 4 px inside, its far side (at angle ``seed``) pulled in by a
    bore of up to 2 px. Returns the generator (to draw on), the points, their angles and the far
    direction."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(min_points, 300))
    ang = rng.uniform(-np.pi, np.pi, n)
    far = np.array([math.cos(seed), math.sin(seed)])
    bore = 0.002 * rng.uniform() * np.maximum(np.cos(ang - seed), 0.0)
    r = 0.02 + rng.normal(0.0, 0.0003, n) - bore
    r[rng.uniform(size=n) < 0.1] -= 0.004
    return rng, np.column_stack((0.001 + r * np.cos(ang), -0.002 + r * np.sin(ang))), ang, far


@pytest.mark.parametrize("seed", range(40))
def test_irls_circle_is_bit_for_bit_the_straightforward_fit(seed):
    # Rims of 10-300 points with noise, ragged outliers and a bore pulling one side in, fitted
    # head-on and oblique, with and without a prior, from a start a little off; and across the
    # band (radius and δ only, sides ±1 and 0).
    rng, q, _, far = _bored_rim(seed, 10)
    n = len(q)
    prior = np.where(rng.uniform(size=n) < 0.3, 0.2, 1.0) if seed % 2 else None
    ones = np.ones(n)
    start = (0.0012, -0.0018, 0.0195, 0.0005 * (seed % 3))
    for far_dir in (None, far):
        args = (q, start, far_dir, 0.001)
        want = _irls_straightforward(*args, ones if prior is None else prior, 0.003)
        assert np.array_equal(irls_circle(*args, prior, 0.003), want)
        side = rng.integers(-1, 2, n).astype(np.int8)
        band = (q, (*start, 0.001), far_dir, 0.001)
        want = _irls_straightforward(*band, ones, 0.003, side)
        assert np.array_equal(irls_circle(*band, None, 0.003, side), want)
        assert np.array_equal(irls_circle(*band, ones, 0.003, side), want)


def _run_to_fixed_point(q, start, far_dir, scale, bore_max_m, side=None):
    """irls_circle run on until its parameters stop moving at 1e-9 px: its state is the
    parameters alone (the weights are recomputed from them), so a restart from its result goes
    on where it stopped, at least one iteration each."""
    params = irls_circle(q, start, far_dir, scale, None, bore_max_m, side)
    for _ in range(200):
        more = irls_circle(q, params, far_dir, scale, None, bore_max_m, side)
        if np.max(np.abs(more - params)) < 1e-9 * scale:
            return more
        params = more
    raise AssertionError("no fixed point")


@pytest.mark.parametrize("seed", range(60))
def test_irls_circle_stops_within_a_thousandth_of_a_pixel_of_its_fixed_point(seed):
    # The stop promises every parameter within 1e-3 px of where the iteration converges, on
    # rims as the detector fits them (seen most of the way round): 60-300 points with 0.3 px
    # noise, ragged mixed pixels inside, a bore pulling the far side in, head-on and oblique,
    # from a start up to a pixel off (a RANSAC circle); and across the band (the wall's points
    # δ = 1.5 px outside the rim or on it, the interior's δ inside). A stop ten times looser
    # leaves some a few thousandths of a pixel off.
    rng, q, ang, far = _bored_rim(seed, 60)
    n = len(q)
    start = np.array((0.001, -0.002, 0.02, 0.0)) + rng.uniform(-0.001, 0.001, 4) * (1, 1, 1, 0)
    side = np.where(rng.uniform(size=n) < 0.7, 1, 0).astype(np.int8)
    side[: n // 3] = -1
    band_q = q + (0.0015 * side)[:, None] * np.column_stack((np.cos(ang), np.sin(ang)))
    band_start = np.array((0.001, -0.002, *start[2:], 0.0))
    for far_dir in (None, far):
        for pts, fit_start, fit_side in ((q, start, None), (band_q, band_start, side)):
            got = irls_circle(pts, fit_start, far_dir, 0.001, None, 0.003, fit_side)
            want = _run_to_fixed_point(pts, fit_start, far_dir, 0.001, 0.003, fit_side)
            assert np.max(np.abs(got - want)) <= 1e-3 * 0.001


def test_an_unpinned_bore_does_not_carry_the_centre_along_the_far_side():
    # Oblique rims (1 px = 1 mm) whose far side a wall of any thickness up to the largest pulls
    # in by s (uniform in [0, 2 px]), their residuals in runs along the rim (a stretch of mixed
    # pixels moves an arc together: 0.4 px, five points a run). The rim pins s only through the
    # bore term's harmonics beyond the first, a fifth of s: fitted free, s traded against the
    # centre along the far side (main's code: 0.24 mm there in median, 0.27 mm in all); with its
    # prior the centre is off 0.13 mm along the far side, 0.18 mm in all.
    along, off = [], []
    for seed in range(40):
        rng = np.random.default_rng(seed)
        ang = np.sort(rng.uniform(-np.pi, np.pi, 100))
        runs = np.repeat(rng.normal(0.0, 0.0004, 20), 5)
        far_ang = rng.uniform(-np.pi, np.pi)
        far = np.array([math.cos(far_ang), math.sin(far_ang)])
        r = 0.02 + runs - 0.002 * rng.uniform() * np.maximum(np.cos(ang - far_ang), 0.0)
        q = np.column_stack((r * np.cos(ang), r * np.sin(ang)))
        cx, cy, _, s = irls_circle(
            q, np.array((0.0003, -0.0002, 0.0199, 0.0)), far, 0.001, None, 0.002
        )
        assert 0.0 <= s <= 0.002
        along.append(abs(cx * far[0] + cy * far[1]))
        off.append(math.hypot(cx, cy))
    assert np.median(along) < 0.00018 and np.median(off) < 0.00022
