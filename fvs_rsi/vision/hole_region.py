"""A second, independent estimate of the hole's circle: from the pixels' area, not the rim's edge.

Every pixel near the fitted rim votes whether its ray passes through the hole: one with depth
deeper than the wall plane by more than the wall's tolerance does, one within it does not. Mixed
pixels in the band on both sides of the rim vote either way at random, as much on the wall's side
as on the hole's: that moves the area's edge radially, not its centre. Pixels without depth do
not vote, but for the stereo shadow (stereo_shadow): inside the rim they are nothing behind the
hole or the shadow, on the wall's side a rim dropout, and an arc of dropout must not pull the
circle over it (the rim fit's problem, vision/rim_circle.py: an unseen edge only bounds the rim
from outside). The shadow, a strip of known width just right of what is seen behind the hole,
votes "hole" whatever depth its mixed pixels take: else the hole's right side would have no
votes there, or wall votes, and the circle would slip left.

Seen obliquely a thick wall shows its bore on the far side, within the wall's noise of it: those
pixels vote "wall". The pixels that see *past* the bore lie inside the front disc (centre c,
radius r) and inside the back one projected along the view, the same disc shifted by
s = thickness·tan(view) towards the near side: the rim pulled in by s·max(0, cos(θ − θ_far)), the
rim fit's model (vision/rim_circle.py), with the rim fit's s. Coverage
σ((r − s·max(0, cos(θ − θ_far)) − ρ)/f), f about a pixel's footprint, is fitted (c, r) by
Gauss-Newton. A region fit sums over the whole band, hundreds of pixels, where the rim fit has
one edge point per pixel along the rim; its errors do not run along whole arcs of the rim the way
the rim fit's do on a small rim.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from fvs_rsi.vision.small_solve import lstsq_small

_ITERATIONS = 12
_REACH_PX = 4.0  # pixels within this many footprints of the rim vote
# The shadow strip reaches this far past its computed width: its end falls inside a pixel
# (0 or 1 px: larger centre errors at 0.9-1.2 m on realistic frames).
_SHADOW_MARGIN_PX = 0.5


class AreaFit(NamedTuple):
    dx_m: float  # the centre, relative to the rim fit's (plane coordinates)
    dy_m: float
    radius_m: float
    # The centre's standard error in its worst direction, from the fit's covariance: how well
    # the votes pin it. Votes "hole" come from the surface behind; with nothing behind only from
    # the mixed pixels of the rim (10-50 % of a 2 px band), and a dropout arc gives none: there
    # the disc is free to slide. On bench_vision --full (seed 1, main's code) the area's centre
    # was about 3 of these off in median; the centre reported had a p99 error of 1.5 px where
    # this was under 0.15 px, 4.4 px where it was 0.4-0.5 px (vision/cross_check.py uses it).
    sigma_m: float


def region_circle(
    q: np.ndarray,
    deep: np.ndarray,
    radius_m: float,
    footprint_m: float,
    far_dir: np.ndarray | None,
    bore_m: float,
) -> AreaFit | None:
    """The hole's disc the votes fit best, in the plane coordinates of ``q`` (the pixel centres
    on the wall, metres, relative to the rim fit's centre); None when too few vote.

    ``deep``: per pixel, whether it votes "hole"; ``far_dir``: the unit direction (plane
    coordinates) in which the bore shows, None head-on; ``bore_m``: its pull-in s, the rim fit's
    (the votes alone barely tell s from a shift and a smaller radius)."""
    rho0 = np.hypot(q[:, 0], q[:, 1])
    near = np.abs(rho0 - radius_m) < _REACH_PX * footprint_m
    q, y = q.compress(near, axis=0), deep[near].astype(np.float64)
    if q.shape[0] < 20 or y.min() == y.max():
        return None
    # A bore that pulls the rim in nowhere (head-on, or s = 0) adds exactly 0: left out.
    far = None if far_dir is None or bore_m == 0.0 else np.asarray(far_dir, dtype=np.float64)
    c = np.array([0.0, 0.0, radius_m])
    f = footprint_m
    # The Jacobian column by column in place, in LAPACK's (column) order: no copies per step.
    jac = np.empty((q.shape[0], 3), order="F")
    qx, qy = q[:, 0].copy(), q[:, 1].copy()  # 1-D: cheaper than the (n, 2) broadcast
    for _ in range(_ITERATIONS):
        dx = qx - c[0]
        dy = qy - c[1]
        rho = np.maximum(np.hypot(dx, dy), 1e-9)
        if far is None:
            arg = c[2] - rho
        else:
            # (n, 2) @ far as BLAS computes it (its rounding, not dx·f0 + dy·f1's)
            cos_far = (q - c[:2]) @ far
            pull = bore_m * np.maximum(cos_far / rho, 0.0)  # s·max(0, cos(θ − θ_far))
            arg = (c[2] - pull) - rho
        # The coverage σ(clip(arg/f, ±30)), in place (np.clip's bounds as two ufuncs).
        cov = arg
        cov /= f
        np.maximum(cov, -30.0, out=cov)
        np.minimum(cov, 30.0, out=cov)
        np.negative(cov, out=cov)
        np.exp(cov, out=cov)
        cov += 1.0
        np.divide(1.0, cov, out=cov)
        g = jac[:, 2]
        np.subtract(1.0, cov, out=g)
        g *= cov
        g /= f  # d cov / d (r_eff − ρ)
        for col, dcol in ((0, dx), (1, dy)):
            np.multiply(g, dcol, out=jac[:, col])
            jac[:, col] /= rho
        resid = y - cov
        step = lstsq_small(jac, resid)
        # A step beyond a footprint: the votes do not pin a disc near the rim fit's; go slowly.
        length = math.sqrt(step.dot(step))  # np.linalg.norm(step), the same arithmetic
        if length > f:
            step *= f / max(length, 1e-12)
            length = math.sqrt(step.dot(step))
        c += step
        if length < 0.01 * f:
            break
    return AreaFit(float(c[0]), float(c[1]), float(c[2]), _centre_sigma(jac, resid))


def _centre_sigma(jac: np.ndarray, resid: np.ndarray) -> float:
    """sqrt of the largest eigenvalue of the centre's 2x2 block of s²·(JᵀJ)⁻¹ (s² the votes'
    residual variance): the centre's standard error in its worst direction; inf when the votes
    leave it free."""
    m = len(resid)
    jtj = jac.T @ jac
    try:
        cov = np.linalg.inv(jtj)[:2, :2] * (float(resid @ resid) / max(m - 3, 1))
    except np.linalg.LinAlgError:
        return math.inf
    # The 2x2 block's larger eigenvalue, in closed form.
    half_tr = 0.5 * (cov[0, 0] + cov[1, 1])
    det = cov[0, 0] * cov[1, 1] - cov[0, 1] * cov[1, 0]
    top = half_tr + math.sqrt(max(half_tr * half_tr - det, 0.0))
    return math.sqrt(top) if math.isfinite(top) and top >= 0.0 else math.inf


def stereo_shadow(
    deep: np.ndarray,
    w_roi: np.ndarray,
    w_wall: np.ndarray,
    fb_px_m: float,
    wall: np.ndarray,
) -> np.ndarray:
    """The stereo shadow of the wall's edge inside the hole: the strip just right of what is
    seen behind it that the right imager (B to the right) cannot see past the rim. It is
    f·B·(w_wall − w_behind) pixels wide (w inverse depth) after the last pixel of the surface
    behind; its pixels have no depth, or a mixed one (the strip is within the mixed band of
    both its edges), and are hole whatever their depth says, where the strip is mostly without
    depth.

    The strip also ends where the wall begins again, at the first run of two wall pixels after
    the surface behind: its start is late (the strip's own mixed pixels next to the surface
    behind are deep too, up to 2 px), and a strip counted from there reached past the rim onto
    the wall, "hole" votes on the wall that moved the centre to +x (docs/vision.md, sixth wave).

    ``deep``: pixels with depth behind the wall (2-D, the region of interest). A pixel of the
    surface behind is one of a run of two deep pixels (a lone deep one may be a mixed pixel on
    the wall's side); ``wall``: pixels with the wall's depth, likewise in a run of two (a lone
    one in the strip may be a mixed pixel)."""
    h, w = deep.shape
    behind = deep.copy()
    behind[:, 1:] &= deep[:, :-1]
    cols = np.broadcast_to(np.arange(w), (h, w))
    last = np.maximum.accumulate(np.where(behind, cols, -1), axis=1)
    start = np.maximum(last, 0)
    # Each row's own columns (np.take_along_axis, as one flat gather: less overhead).
    rows = np.arange(0, h * w, w)[:, None]
    start_flat = start + rows
    w_behind = np.take(w_roi, start_flat)
    width_px = fb_px_m * (w_wall - w_behind) + _SHADOW_MARGIN_PX
    # A strip that is there: at least a third of it without depth (the rest mixed pixels, at
    # most half of a band); a frame without the shadow (another camera) has none.
    none = np.cumsum(w_roi == 0.0, axis=1)
    # An end before the row's start (no surface behind yet in the row, or a negative width) is
    # where the strip is not there whatever it reads: any column of the row will do.
    end = np.minimum(np.maximum(last + width_px.astype(int), 0), w - 1)
    dark = np.take(none, end + rows) - np.take(none, start_flat) >= np.maximum(width_px / 3.0, 1.0)
    # Each row's first run of two wall pixels after its start (w: none).
    pair = np.zeros_like(wall)
    pair[:, :-1] = wall[:, :-1] & wall[:, 1:]
    next_pair = np.minimum.accumulate(np.where(pair, cols, w)[:, ::-1], axis=1)[:, ::-1]
    wall_again = np.take(next_pair, np.minimum(start + 1, w - 1) + rows)
    return (last >= 0) & ~deep & (cols - last <= width_px) & dark & (cols < wall_again)
