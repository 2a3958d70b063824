"""The rim circle in the wall plane from edge points with outliers (pure, numpy).

RANSAC of 3-point circles (hypotheses chosen by their *seen* support), then Gauss-Newton with
Huber weights on the inliers, re-selected once. The rim model is a circle plus a bore term
s·max(0, cos(θ − θ_far)): seen obliquely, a thick wall shows its bore on the far side of the
rim, and its first pixels lie within the wall's noise, pulling the rim in there. The rim hardly
tells s apart from the circle (irls_circle), so s has a prior: the wall's thickness anywhere up
to the largest the model allows.

An edge point is *unseen* when its hole-side pixel shows no depth edge (a dropout, the stereo
shadow, nothing behind): there the edge only bounds the rim from outside.
"""

from __future__ import annotations

import math

import numpy as np

from fvs_rsi.vision.small_solve import solve_small

RIM_BINS = 24  # angular bins for the seen fraction of the rim
RIM_INLIER_PX = 1.5  # an edge point within this many pixels of the circle is on the rim
_MIN_RANSAC_SHARE = 0.5  # below this share on the best RANSAC circle a candidate is dropped early
_IRLS_ITERATIONS = 12
# The IRLS stops when no parameter moved by more than this (px of the wall's footprint). Near
# the fixed point an iteration more than halves the distance left, so the stop leaves every
# parameter within this of it (0.91 of it at most over 4,052 converged fits of bench_vision's
# frames; a fit at the iteration cap is not converged either way). A fixed fraction of a pixel
# rather than of each fit's own standard error: the least that error gets is the centre's
# rms·sqrt(2/n) of a large rim seen close (0.3 px rms over 600 edge points: 0.017 px; 0.023 px
# the least measured), and 1e-3 px is under a tenth of it (under 0.5 % more doubt, in
# quadrature) and 1/350 of the error actually left (the cross check's 0.35 px floor). Scaled by
# each fit's rms/sqrt(n) it saved no more iterations at the same worst ratio (docs/vision_speed.md).
_IRLS_STOP_PX = 1e-3
_UNSEEN_OUTER_PX = 0.75  # an unseen point outside the circle counts only within this many px
_UNSEEN_WEIGHT = 0.2  # ... and weighs this much where the seen points span _SEEN_SPAN
_SEEN_SPAN = 0.75
# The bore's pull s = t·tan(view) for a wall of thickness t, taken anywhere in 0 to the thickest
# (0 ≤ s ≤ bore_max_m): mean bore_max_m/2, variance bore_max_m²/12. It is weighed against the rim's
# residuals as if each had this standard deviation, in footprints: the residuals' rms is 0.3-0.5
# px, but they come in runs along the rim (lag-1 correlation 0.5-0.7, detector._effective_points:
# a point is worth a third to a sixth of one), about a pixel each.
_BORE_PRIOR_RESIDUAL = 1.0
_MIN_SIDE_POINTS = 6  # δ is fitted only with this many points on each side of the band
_INNER_SEARCH_PX = 4.0  # how far inside the wall fit the interior's boundary is first looked for
# The IRLS's normal equations get this ridge (a rim seen as a short arc leaves them near-singular).
_RIDGE = {k: 1e-12 * np.eye(k) for k in (2, 3, 4)}
for _ridge in _RIDGE.values():
    _ridge.flags.writeable = False


def robust_circle(
    q: np.ndarray,
    unseen: np.ndarray,
    footprint: float,
    far_dir: np.ndarray | None,
    bore_max_m: float,
    rng: np.random.Generator,
) -> tuple[tuple[float, float, float, float] | None, np.ndarray]:
    """Circle (cx, cy, r, bore s) through 2-D points with outliers: RANSAC of 3-point circles,
    then Gauss-Newton with Huber weights on the inliers, re-selected once. Without a far
    direction (a view along the axis) s stays 0."""
    n = len(q)
    none = np.zeros(n, dtype=bool)
    if n < 6:
        return None, none
    thr = RIM_INLIER_PX * footprint
    tri = rng.integers(0, n, (64, 3))
    pts = q[tri]  # (64, 3, 2)
    a = np.concatenate((pts, np.ones((64, 3, 1))), axis=2)
    rhs = -(pts**2).sum(axis=2)
    good = np.abs(np.linalg.det(a)) > 1e-12
    if not np.any(good):
        return None, none
    sol = np.linalg.solve(a[good], rhs[good][..., None])[..., 0]  # x² + y² + D x + E y + F = 0
    cxs, cys = -sol[:, 0] / 2.0, -sol[:, 1] / 2.0
    r2 = cxs**2 + cys**2 - sol[:, 2]
    ok = r2 > 0.0
    if not np.any(ok):
        return None, none
    cxs, cys, rs = cxs[ok], cys[ok], np.sqrt(r2[ok])
    # (points, hypotheses) arrays of a few hundred kB: in place where the values allow it.
    # |p − c| as sqrt(dx² + dy²), not np.hypot (two to three times slower on these arrays):
    # the two differ in the last bit at most, so the chosen hypothesis is the same unless two
    # supports tie to within that (the circles themselves, and what follows, are unchanged).
    signed = q[:, 0, None] - cxs
    signed *= signed
    dy = q[:, 1, None] - cys
    dy *= dy
    signed += dy
    np.sqrt(signed, out=signed)
    signed -= rs
    # The hypothesis is chosen by its seen support first, and by how close the points lie
    # (MSAC: each counts 1 − (res/thr)², so a circle a pixel off, its points still within the
    # threshold, loses to the one through them). An unseen point only bounds the rim from
    # outside: it counts within the window the inliers are chosen by (up to _UNSEEN_OUTER_PX
    # outside), so a dropout's outer edge, a few px outside the rim, does not carry a circle
    # through it.
    outer = np.where(unseen, _UNSEEN_OUTER_PX * footprint, thr)[:, None]
    closeness = signed / thr
    np.square(closeness, out=closeness)
    np.subtract(1.0, closeness, out=closeness)
    support = np.where((signed > -thr) & (signed < outer), closeness, 0.0)
    support *= np.where(unseen, _UNSEEN_WEIGHT, 1.0)[:, None]
    best = int(np.argmax(support.sum(axis=0)))
    # No circle carries most of these edge points: not a round hole. An unseen point outside
    # the circle does not count against it (the detector's inlier share does the same): an
    # invalid patch of the wall touching the rim joins the hole's region, and its outline, all
    # unseen and outside, made most of the edge points (0.31-0.45 m, speckle: the hole dropped).
    on_rim = np.count_nonzero(np.abs(signed[:, best]) < thr)
    beyond = np.count_nonzero(unseen & (signed[:, best] >= thr))
    if on_rim < _MIN_RANSAC_SHARE * (n - beyond):
        return None, none
    params = np.array([cxs[best], cys[best], rs[best], 0.0])
    # An unseen edge point (no depth on its hole side) only bounds the rim from outside: where a
    # dropout hides the rim it lies a few pixels out. Outside the circle it counts only when close.
    outer = np.where(unseen, _UNSEEN_OUTER_PX * footprint, thr)
    res = circle_residuals(q, (cxs[best], cys[best], rs[best], 0.0), None)
    inl = (res > -thr) & (res < outer)
    # Beside no depth, mixed pixels that look like wall fatten the wall into the hole (nothing
    # votes against them), pulling the rim in there: where most of the rim is seen against a
    # surface behind, the unseen part (the stereo shadow) weighs less.
    # Only where the seen part alone spans most of the rim: an arc leaves the centre free to
    # slide towards its open side.
    ang = np.arctan2(q[:, 1] - cys[best], q[:, 0] - cxs[best])
    seen_bins = distinct_count(((ang[~unseen] + np.pi) / (2 * np.pi) * RIM_BINS).astype(int))
    prior = None  # (all ones)
    if seen_bins >= _SEEN_SPAN * RIM_BINS:
        prior = np.where(unseen, _UNSEEN_WEIGHT, 1.0)
    for _ in range(2):
        if np.count_nonzero(inl) < 5:
            return None, none
        q_in = q.compress(inl, axis=0)  # (boolean row indexing costs several times more)
        prior_in = None if prior is None else prior[inl]
        params = irls_circle(q_in, params, far_dir, footprint, prior_in, bore_max_m)
        res = circle_residuals(q, params, far_dir)
        inl = (res > -thr) & (res < outer)
    if np.count_nonzero(inl) < 5 or not np.all(np.isfinite(params)) or params[2] <= 0.0:
        return None, none
    return (float(params[0]), float(params[1]), float(params[2]), float(params[3])), inl


def distinct_count(values: np.ndarray) -> int:
    """How many distinct values (np.unique(values).size), by counting: the angular bins of a
    rim are small non-negative integers, and a sort costs more than a count."""
    if values.size == 0:
        return 0
    if values.min() < 0:  # not bins (a non-finite angle): as np.unique counts them
        return int(np.unique(values).size)
    return int(np.count_nonzero(np.bincount(values)))


def circle_residuals(
    q: np.ndarray,
    params: np.ndarray | tuple[float, ...],
    far_dir: np.ndarray | None,
    side: np.ndarray | None = None,
) -> np.ndarray:
    """Distance of each point from the rim model: |p − c| − r + s·max(0, cos(θ − θ_far)),
    minus side·δ when the points' sides of the mixed-pixel band are given (params[4] = δ)."""
    dx, dy = q[:, 0] - params[0], q[:, 1] - params[1]
    d = np.hypot(dx, dy)
    res = d - params[2]
    if side is not None and len(params) > 4:
        res = res - side * params[4]
    if far_dir is not None:
        res += params[3] * np.maximum((dx * far_dir[0] + dy * far_dir[1]) / np.maximum(d, 1e-12), 0)
    return res


def irls_circle(
    q: np.ndarray,
    start: np.ndarray,
    far_dir: np.ndarray | None,
    scale: float,
    prior: np.ndarray | None,
    bore_max_m: float,
    side: np.ndarray | None = None,
) -> np.ndarray:
    """Gauss-Newton on the rim model with Huber weights (iteratively reweighted): points more
    than ``scale`` off the circle (ragged mixed pixels the vote left) count linearly, not
    quadratically. Without a far direction the bore term s stays 0. With ``side`` (and a
    5-parameter start) only the radius and the band δ are fitted, the centre and the bore
    held (refine_across_band). ``prior``: each point's weight, None for all ones.

    The bore term differs from a shift of the circle only by its harmonics beyond the first:
    max(0, cos φ) = 1/π + cos φ/2 + (2/3π)·cos 2φ − …, so the rim pins s only through those, a
    fifth of s, and a free s traded against the centre along the far side (0.6 m, bench_vision's
    views: s came out anywhere in [0, bore_max_m], 40 % at 0, and each mm of it moved the centre
    0.7-0.8 mm along the far side; the centre's error along it 0.34-0.47 mm median against
    0.15-0.18 mm across). So s has the prior of _BORE_PRIOR_RESIDUAL: where the rim has the
    leverage (large, many points, seen obliquely) it decides s, where it has not the prior's
    mean does, and as the view turns head-on bore_max_m, the prior's mean and its spread go to
    0 together (no switch: the term fades out)."""
    p0 = [float(v) for v in start]
    band = side is not None and len(p0) > 4
    cx, cy, r, s = p0[:4]
    delta = p0[4] if len(p0) > 4 else 0.0
    n = len(q)
    # The rims hold about a hundred points: each numpy call's overhead costs more than its
    # arithmetic. So the parameters are Python floats (the same IEEE sums as in an array),
    # arrays are written in place, and a term that is exactly 0 is not computed.
    # The fitted columns of the Jacobian: (cx, cy, r[, s]), or (r, δ) across the band.
    if side is not None and band:
        # d res/dr = −1, d res/dδ = −side: the same every iteration.
        band_f = side.astype(np.float64)
        jac = np.column_stack((np.full(n, -1.0), -band_f))
    else:
        jac = np.empty((n, 4 if far_dir is not None else 3))
        jac[:, 2] = -1.0
    ridge = _RIDGE[jac.shape[1]]
    # The prior on s as one more row of the normal equations: weight σ_res²/var(s).
    fit_bore = far_dir is not None and not band and bore_max_m > 0.0
    bore_mean = 0.5 * bore_max_m
    bore_weight = 12.0 * (_BORE_PRIOR_RESIDUAL * scale / bore_max_m) ** 2 if fit_bore else 0.0
    # Columns as 1-D arrays where they can be (numpy's (n, 2) broadcasts cost several times
    # more); u stays (n, 2) for the product with the far direction (BLAS's arithmetic).
    qx, qy = q[:, 0].copy(), q[:, 1].copy()
    u = np.empty((n, 2))
    ux, uy = u[:, 0], u[:, 1]
    weight = np.empty(n)
    for iteration in range(_IRLS_ITERATIONS):
        if iteration == 0 or not band:  # across the band the centre is held: the same values
            dx = qx - cx
            dy = qy - cy
            dist = np.hypot(dx, dy)
            d = np.maximum(dist, 1e-12)
            np.divide(dx, d, out=ux)
            np.divide(dy, d, out=uy)
            if far_dir is not None:
                cos_far = u @ far_dir
                cos_on = np.maximum(cos_far, 0.0)
        res = dist - r  # the rim model's residual (circle_residuals)
        if band:
            res -= band_f * delta
        if far_dir is not None:
            res += s * cos_on
        if not band:
            np.negative(ux, out=jac[:, 0])
            np.negative(uy, out=jac[:, 1])
            if far_dir is not None:
                if s != 0.0:  # with s = 0 the pull's term is 0: −u − 0 is −u
                    # d cos/dc = −(f − cos·u)/d
                    pull = s * (cos_far > 0.0)
                    jac[:, 0] -= pull * (far_dir[0] - cos_far * ux) / d
                    jac[:, 1] -= pull * (far_dir[1] - cos_far * uy) / d
                jac[:, 3] = cos_on
        np.abs(res, out=weight)
        np.maximum(weight, 1e-15, out=weight)
        np.divide(scale, weight, out=weight)
        np.minimum(weight, 1.0, out=weight)
        if prior is not None:
            weight *= prior
        jw_t = (jac * weight[:, None]).T
        normal = jw_t @ jac + ridge
        gradient = jw_t @ res
        if fit_bore:
            normal[3, 3] += bore_weight
            gradient[3] += bore_weight * (s - bore_mean)
        step = solve_small(normal, -gradient).tolist()
        before = (cx, cy, r, s, delta)
        if band:
            r += step[0]
            delta = max(delta + step[1], 0.0)  # the wall's boundary lies outside the interior's
        else:
            cx += step[0]
            cy += step[1]
            r += step[2]
            if far_dir is not None:
                s += step[3]
        # The bore only pulls the rim in, and no more than the wall's thickness allows: left
        # free, s trades against the centre when part of the rim is unseen.
        s = min(max(s, 0.0), bore_max_m)
        # Converged when the parameters stop moving (after the bound: at the bound the step
        # asked for s stays the same every iteration, and the parameters do not move), or
        # when one is not finite.
        change = max(
            abs(cx - before[0]), abs(cy - before[1]), abs(r - before[2]),
            abs(s - before[3]), abs(delta - before[4]),
        )  # fmt: skip
        if change < _IRLS_STOP_PX * scale or not all(map(math.isfinite, (cx, cy, r, s, delta))):
            break
    return np.array((cx, cy, r, s, delta)[: len(p0)])


def refine_across_band(
    q: np.ndarray,
    unseen: np.ndarray,
    side: np.ndarray,
    inl: np.ndarray,
    q_inner: np.ndarray,
    start: tuple[float, float, float, float],
    far_dir: np.ndarray | None,
    footprint: float,
    bore_max_m: float,
) -> tuple[tuple[float, float, float, float, float], np.ndarray]:
    """The rim between the wall's boundary and the interior's (vision/rim_sides.py).

    ``q``, ``unseen``, ``side``, ``inl``: the wall's edge points, which are unseen, their side
    (+1: against a mixed pixel, 0: against the interior or no depth) and which are rim inliers
    of ``start`` (cx, cy, r, s, from robust_circle); ``q_inner``: the interior's edge points
    against mixed pixels. The model adds the band δ: a wall point against a mixed pixel lies δ
    outside the rim, an interior point δ inside. Only the radius and δ are fitted: the band
    moves the wall's boundary out evenly all round (the radius, not the centre), and the
    interior is seen only where the surface behind is (not in the stereo shadow): it would pull
    a free centre its way. Returns (cx, cy, r, s, δ) and the wall's rim
    inliers for it (re-selected twice, as robust_circle does); ``start`` with δ = 0 and ``inl``
    when either side has too few points to fit δ."""
    thr = RIM_INLIER_PX * footprint
    outer = np.where(unseen, _UNSEEN_OUTER_PX * footprint, thr)
    params = np.array((*start, 0.0))
    wall_inl = inl
    # The interior's boundary lies up to two band widths inside the wall's (2 px each on a
    # D435): first taken that far in, then within the threshold of the fitted model.
    lo, hi = -_INNER_SEARCH_PX * footprint, 0.5 * thr
    for _ in range(2):
        res_in = circle_residuals(q_inner, params, far_dir, np.full(len(q_inner), -1, np.int8))
        inner = (res_in > lo) & (res_in < hi)
        lo, hi = -thr, thr
        if min(np.count_nonzero(wall_inl & (side > 0)), np.count_nonzero(inner)) < _MIN_SIDE_POINTS:
            return (*start, 0.0), inl
        pts = np.concatenate((q.compress(wall_inl, axis=0), q_inner.compress(inner, axis=0)))
        sides = np.concatenate((side[wall_inl], np.full(np.count_nonzero(inner), -1, np.int8)))
        params = irls_circle(pts, params, far_dir, footprint, None, bore_max_m, sides)
        if not np.all(np.isfinite(params)) or params[2] <= 0.0:
            return (*start, 0.0), inl
        res = circle_residuals(q, params, far_dir, side)
        wall_inl = (res > -thr) & (res < outer)
    if np.count_nonzero(wall_inl) < 5:
        return (*start, 0.0), inl
    return (
        float(params[0]),
        float(params[1]),
        float(params[2]),
        float(params[3]),
        float(params[4]),
    ), wall_inl
