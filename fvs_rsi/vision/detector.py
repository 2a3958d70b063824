"""The hole detector: one depth image in, the hole frame in the camera frame out (pure, numpy).

The physics it leans on. A stereo camera measures disparity δ = f·B/z with a roughly constant
error σ_d (≈ 0.08 px on a D435), which is why depth noise grows as σ_z = z²·σ_d/(f·B). In
*inverse depth* w = 1/z that noise is constant, σ_w = σ_d/(f·B), and a plane n·p = d seen along
the ray r = (xn, yn, 1) of a pixel has w = (n/d)·r: linear in the pixel's normalised coordinates.
So the wall is found and fitted by ordinary least squares of w on (xn, yn, 1) — the best estimator
for that noise, with one threshold valid at every distance — and an invalid pixel (w = 0) is
never near the wall.

Steps:
1. Planes: RANSAC of w = a·xn + b·yn + c on a 16-px grid (hypotheses from nearby triplets, so a
   second plane does not spoil them), least-squares refit on the inliers, which must form a
   coherent patch (not points that fit by chance); up to three planes, biggest first, each tried
   until one holds a hole.
2. Candidates at half resolution: pixels off the plane (invalid, deeper, or in front of it),
   after the mixed-pixel vote (vision/edge_band.py: a 3x3 majority of wall/not-wall that gives
   pixels without depth no vote), form connected regions; a hole is one surrounded by wall (not
   touching the image border), of the expected size at that depth ([vision] expected_radius_m
   ± radius_tolerance), mostly not *in front* of the wall (that would be clutter).
3. Per candidate at full resolution: a local plane from the wall around it (the hole axis is
   its normal); wall/not-wall again with the vote, islands of wall-like mixed pixels inside the
   hole filled; the edge between pixel pairs (midpoints: ±0.5 px), each edge point carried along
   its ray onto the local plane (so depth noise does not enter the rim at all), and marked
   *unseen* when its hole-side pixel has no depth (a dropout, the stereo shadow, nothing behind:
   there the edge only bounds the rim from outside); a circle fitted in the plane (RANSAC
   start, Gauss-Newton with Huber weights on the inliers, re-selected once), its radius then
   refitted with the interior's edge (vision/rim_sides.py: mixed pixels put the wall's edge
   outside the rim and the interior's inside it by as much); checks: enough rim
   points, enough of the rim seen, a small residual, a plausible radius, and some depth edge
   (a round blob of no depth in the wall is not a hole).
4. Several holes: the one nearest the previous estimate when one is given, else the one nearest
   the image centre; the result says which rule chose it.

Tracking: given the previous pose, the region around its image is searched first (a few ms);
the full frame only when that finds nothing.

A hole the image border cuts never becomes a candidate (its region touches the border), so it
is "not found", never a confident wrong pose.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
from scipy import ndimage

from fvs_rsi.vision.cross_check import cross_check
from fvs_rsi.vision.edge_band import vote_wall
from fvs_rsi.vision.hole_frame import ReferenceParallelError, hole_frame
from fvs_rsi.vision.hole_region import region_circle, stereo_shadow
from fvs_rsi.vision.intrinsics import Intrinsics
from fvs_rsi.vision.inverse_depth import inverse_depth
from fvs_rsi.vision.masks import dilate_square, fill_holes, label4
from fvs_rsi.vision.rim_circle import (
    RIM_BINS,
    circle_residuals,
    distinct_count,
    refine_across_band,
    robust_circle,
)
from fvs_rsi.vision.rim_sides import interior, rim_edges
from fvs_rsi.vision.small_solve import lstsq_small, median, planes_through, solve_small
from fvs_rsi.vision.tracking import (
    TRACK_MARGIN_PX,
    ransac_trials,
    tracking_roi,
    wall_from_pose,
)
from fvs_rsi.vision.vec3 import cross3, norm3

# Why a frame has no hole. The handoff to the service carries the index into this tuple.
REASONS: tuple[str, ...] = (
    "no_valid_depth",
    "no_plane",
    "no_hole",
    "hole_cut_by_border",
    "too_few_rim_points",
    "rim_mostly_hidden",
    "rim_not_circular",
    "radius_out_of_range",
    "reference_parallel_to_axis",
    "no_depth_edge",
    "bad_frame",  # the frame itself is unusable (wrong size or type for its intrinsics)
)

# "tracked": found in the region around the previous pose's image (then the rule inside it).
SELECTIONS: tuple[str, ...] = ("only", "image_centre", "previous", "tracked")

_SEARCH_STRIDE = 2  # px: candidates are searched at half resolution
_PLANE_STRIDE = 8  # in search pixels: the RANSAC grid is every 16th image pixel
_MIN_COHERENCE = 0.5  # a plane's inliers must be a surface, not scattered points
_TRACK_MIN_SCORE = 0.5  # a doubtful find in the tracked region: the full frame is searched too
# The fewest random wall hypotheses in a tracked region, however well the previous wall fits:
# some triplets fall off the grid or on another surface and are dropped.
_MIN_TRACKED_HYPOTHESES = 8
_MAX_WALL_M = 0.02  # the thickest wall whose bore the rim model allows for
_BESIDE_NONE_SIGMAS = 1.5  # the wall band for a pixel next to no depth, in σ
# The quality score's core: the reported centre's predicted standard error on the wall
# (vision/cross_check.py), in millimetres: a wrong find is one 5 mm off (bench_vision), and a
# centre known to 0.8 mm has that a 6σ away; at 1.6 mm (3σ) it is not used. In pixels alone
# (0.1-0.4 px before) the same doubt was 0.3 mm at 0.3 m and 1.4 mm at 1.5 m: confident wrong
# finds beyond 1.2 m (bench_vision --full: 87 in two runs), over-cautious misses near.
_SIGMA_GOOD_M = 0.0008
_SIGMA_BAD_M = 0.0016
# The mixed-pixel band around a rim, in pixels on each side (a D435's: one to a few pixels;
# the synthetic camera's 2): depth-edge evidence is looked for in it on both sides of the rim.
_MIXED_BAND_PX = 2
# A depth edge needs the off-wall pixels in that band to lie deeper than the wall beyond chance:
# at most this probability that they would lie as far behind the wall as they do if each were in
# front or behind with even odds and at like distances, as an invalid patch's border outliers
# are (a disparity error of either sign; _deeper_beyond_chance). About 2.4 blobs a view reach
# this test in a hostile hole-less set, six hole-sized blobs a view (bench_vision.py --hostile):
# 0.5 false finds expected in 2,000 such views. 1e-5 lost frames of 20 mm
# holes with nothing behind at 0.6 m (test_each_artifact_at_its_worst) and of a 10 mm one with
# the stereo shadow over it (test_a_small_hole_at_working_range_is_found_in_every_frame).
_DEPTH_EDGE_ALPHA = 1e-4
# Up to this many pixels the signed-rank test's tail is summed exactly, beyond by its normal
# approximation (within a few per cent of the tail there).
_EXACT_RANKS_MAX = 80
# Below this obliquity the far side is not known: the local plane's normal is off by about
# 0.02° (3.5e-4), and the largest bore pull left, _MAX_WALL_M·tan, is 20 µm. Above it the bore
# term fades in with the view (its prior, rim_circle.irls_circle), no step.
_MIN_BORE_TAN = 1e-3
# The radius check allows for the measurement's bias, in pixels: where the mixed-pixel band is
# not taken out (refine_across_band needs points on both sides of it: not on a small rim with
# nothing behind) the rim lies up to the band's width out, 2 px on a D435 (10 mm at 1.2 m came
# out 13-15 mm, beyond 10 mm + 30 %); inwards the pixel grid's half pixel.
_RADIUS_OUT_PX = 2.0
_RADIUS_IN_PX = 0.5
_LOCAL_PLANE_M = 0.12  # the local plane takes the wall this far around the hole (at least)
_LOCAL_PLANE_MAX_POINTS = 3000
_MAX_NOISE_SCALE = 4.0  # a wall noisier than this times the model is not trusted as one
# At most this many regions (the largest) get the full-resolution fit. A wall at the camera's
# minimum range drops pixels in speckle: a thousand small hole-sized regions, each a circle fit,
# seconds a frame. A real hole is among the largest regions off its wall.
_MAX_CANDIDATES = 8


@dataclass(frozen=True, slots=True)
class DetectorParams:
    baseline_m: float = 0.05  # stereo baseline B (D435)
    subpixel_rms_px: float = 0.08  # σ_d the wall's noise is judged against
    inlier_sigmas: float = 4.0  # a pixel is wall within this many σ of the plane
    rim_deeper_sigmas: float = 2.5  # ... but at the rim only this many σ deeper than it
    flatness_m: float = 0.001  # wall unevenness allowed on top of the noise
    min_range_m: float = 0.15
    max_range_m: float = 4.0
    # The hole looked for ([vision] expected_radius_m, radius_tolerance): radii within
    # expected·(1 ± tolerance) are candidates, others (other holes, round things) are not.
    expected_radius_m: float = 0.02
    radius_tolerance: float = 0.3
    min_rim_points: int = 12
    # Rejection limits (each also the zero of its factor in the quality score):
    min_rim_fraction: float = 0.6  # share of the rim's angular bins holding rim points
    # Share of the (not hidden) edge points on the fitted circle: mixed pixels the vote leaves
    # make the rim ragged, 10-30 % of the edge points lie over 1.5 px off it on real-like data.
    min_rim_inlier_share: float = 0.65
    max_rim_rms_px: float = 0.9  # RMS distance of rim points from the circle, in pixels
    # Share of the rim points with depth on their hole side (a depth edge: a surface behind, the
    # bore, or mixed pixels straddling the rim). A blob of no depth in the wall (low texture, a
    # specular spot) has none and can be as round as a hole with nothing behind it.
    min_depth_edge_share: float = 0.04
    # A wall pixel's weight in the mixed-pixel vote, in half votes (vision/edge_band.py): 2 is
    # symmetric. 4 (double) pulls the wall's boundary back in under mixed pixels but also where
    # the bore of a thick wall is seen without them (1.4 -> 2.1 mm centre error, 1.0 m,
    # 15°/-13°); the band's outward bias is taken out by the two-sided rim (vision/rim_sides.py)
    # instead, and 4 lowers the found rate on realistic frames (docs/vision.md).
    wall_votes: int = 2
    max_planes: int = 3
    ransac_hypotheses: int = 96
    seed: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.expected_radius_m) and self.expected_radius_m > 0.0):
            raise ValueError("expected_radius_m must be > 0")
        if not 0.0 < self.radius_tolerance < 1.0:
            raise ValueError("radius_tolerance must be in (0, 1)")
        if not 1 <= self.wall_votes <= 8:
            raise ValueError("wall_votes must be 1..8 (half votes)")

    @property
    def min_radius_m(self) -> float:
        return self.expected_radius_m * (1.0 - self.radius_tolerance)

    @property
    def max_radius_m(self) -> float:
        return self.expected_radius_m * (1.0 + self.radius_tolerance)


@dataclass(frozen=True, slots=True)
class HoleQuality:
    score: float  # overall, in [0, 1]: what the service thresholds
    plane_inliers: int  # wall pixels in the local plane fit around the hole
    plane_rms_m: float  # their RMS distance from the plane
    rim_fraction: float  # share of the rim's angular bins that hold rim points
    circle_residual_m: float  # RMS distance of the rim inliers from the fitted circle
    rim_points: int  # rim inliers used for the circle


@dataclass(frozen=True, slots=True)
class HoleDetection:
    found: bool
    reason: str | None  # one of REASONS when not found
    t_cam_hole: np.ndarray | None  # 4x4, metres
    radius_m: float | None
    quality: HoleQuality | None  # of the chosen hole, or of the best rejected candidate
    selection: str | None  # one of SELECTIONS when found
    candidates: int  # holes that passed every check

    @property
    def score(self) -> float:
        return self.quality.score if (self.found and self.quality is not None) else 0.0


@dataclass(frozen=True, slots=True)
class _Plane:
    coef: np.ndarray  # (a, b, c): w = a·xn + b·yn + c
    support: int
    # Measured noise over the model's (>= 1): close range, a poorly textured or lit wall.
    noise_scale: float = 1.0


@dataclass(slots=True)
class _Candidate:
    centre_cam: np.ndarray
    normal: np.ndarray
    radius_m: float
    quality: HoleQuality
    reason: str | None  # None when it passed every check
    bore_m: float = 0.0  # the rim fit's pull-in s on the bore's side (vision/rim_circle.py)
    rim_sigma_px: float = math.inf  # the rim fit centre's predicted standard error


def detect_hole(
    depth: np.ndarray,
    intrinsics: Intrinsics,
    reference_dir: np.ndarray | tuple[float, float, float] = (0.0, 1.0, 0.0),
    *,
    depth_units_m: float = 0.001,
    previous: np.ndarray | None = None,
    params: DetectorParams = DetectorParams(),
) -> HoleDetection:
    """Find the hole in one depth image.

    ``depth``: (height, width) integers in ``depth_units_m`` (Z16, 0 = no depth) or floats in
    metres (0 or non-finite = no depth). ``reference_dir``: in camera coordinates; its projection
    onto the wall plane is the hole frame's x axis. ``previous``: the last T_cam_hole, to follow
    that hole when several are in view.
    """
    if depth.ndim != 2 or depth.shape != (intrinsics.height, intrinsics.width):
        raise ValueError(
            f"depth image is {'x'.join(map(str, depth.shape[::-1]))}, intrinsics say "
            f"{intrinsics.width}x{intrinsics.height}"
        )
    if depth.dtype == np.bool_ or not (
        np.issubdtype(depth.dtype, np.integer) or np.issubdtype(depth.dtype, np.floating)
    ):
        raise ValueError(f"depth image must be integer (Z16) or float metres, not {depth.dtype}")
    if not (math.isfinite(depth_units_m) and depth_units_m > 0.0):
        raise ValueError("depth units must be a finite number > 0")
    ref = np.asarray(reference_dir, dtype=float)
    if ref.shape != (3,) or not np.all(np.isfinite(ref)) or not np.any(ref):
        raise ValueError("reference direction must be a finite non-zero 3-vector")
    prev = None
    if previous is not None:
        prev = np.asarray(previous, dtype=float)
        if prev.shape != (4, 4) or not np.all(np.isfinite(prev)):
            raise ValueError("previous must be a finite 4x4 pose")
        roi = tracking_roi(prev, intrinsics, params.max_radius_m + _LOCAL_PLANE_M)
        if roi is not None:
            (v0, v1), (u0, u1) = roi
            crop = Intrinsics(
                u1 - u0, v1 - v0, intrinsics.fx, intrinsics.fy,
                intrinsics.ppx - u0, intrinsics.ppy - v0,
            )  # fmt: skip
            # The crop's rays are the frame's, sliced: (i − (ppx − u0))/fx and (u0 + i − ppx)/fx
            # are the same one rounding of the same number (ppx − u0 is exact).
            xn, yn = _rays(intrinsics)
            crop_rays = (xn[u0:u1], yn[v0:v1])
            tracked = _detect(
                depth[v0:v1, u0:u1], crop, crop_rays, ref, depth_units_m, prev, params, hint=prev
            )
            if tracked.found and tracked.score >= _TRACK_MIN_SCORE:
                return replace(tracked, selection="tracked")
            full = _detect(depth, intrinsics, (xn, yn), ref, depth_units_m, prev, params)
            if tracked.found and tracked.score > full.score:
                return replace(tracked, selection="tracked")
            return full
    return _detect(depth, intrinsics, _rays(intrinsics), ref, depth_units_m, prev, params)


@lru_cache(maxsize=8)
def _rays(intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """The image's xn per column and yn per row (float32), built once per camera mode: read-only,
    shared by every frame."""
    xn, yn = intrinsics.ray_coordinates(np.float32)
    xn.flags.writeable = False
    yn.flags.writeable = False
    return xn, yn


def _detect(
    depth: np.ndarray,
    intrinsics: Intrinsics,
    rays: tuple[np.ndarray, np.ndarray],
    ref: np.ndarray,
    depth_units_m: float,
    previous: np.ndarray | None,
    params: DetectorParams,
    hint: np.ndarray | None = None,
) -> HoleDetection:
    """One search of ``depth``. ``hint`` (a tracked region only: the previous T_cam_hole) lends
    the wall's RANSAC its wall as a hypothesis and bounds where the hole's region is looked for
    (_Run._search_window)."""
    run = _Run(depth, intrinsics, rays, depth_units_m, params, hint)
    if not run.has_depth:
        return _not_found("no_valid_depth", None)
    accepted: list[_Candidate] = []
    rejected: list[_Candidate] = []
    cut_by_border = False
    planes_seen = 0
    for plane in run.planes():
        planes_seen += 1
        found, failed, cut = run.holes_in(plane)
        accepted += found
        rejected += failed
        cut_by_border |= cut
        if accepted:
            break
    if planes_seen == 0:
        return _not_found("no_plane", None)
    if not accepted:
        if rejected:
            best = max(rejected, key=lambda c: c.quality.score)
            return _not_found(best.reason or "no_hole", best.quality)
        return _not_found("hole_cut_by_border" if cut_by_border else "no_hole", None)
    chosen, selection = _select(accepted, intrinsics, previous)
    try:
        t_cam_hole = hole_frame(chosen.centre_cam, chosen.normal, ref)
    except ReferenceParallelError:
        return _not_found("reference_parallel_to_axis", chosen.quality)
    return HoleDetection(
        True, None, t_cam_hole, chosen.radius_m, chosen.quality, selection, len(accepted)
    )


def _not_found(reason: str, quality: HoleQuality | None) -> HoleDetection:
    return HoleDetection(False, reason, None, None, quality, None, 0)


# What a caller reports for a frame detect_hole refused (ValueError: wrong size or type).
BAD_FRAME = _not_found("bad_frame", None)


def _select(
    accepted: list[_Candidate], intrinsics: Intrinsics, previous: np.ndarray | None
) -> tuple[_Candidate, str]:
    if len(accepted) == 1:
        return accepted[0], "only"
    if previous is not None:
        prev_centre = np.asarray(previous, dtype=float)[:3, 3]
        return min(accepted, key=lambda c: float(np.linalg.norm(c.centre_cam - prev_centre))), (
            "previous"
        )
    centre_px = np.array([intrinsics.ppx, intrinsics.ppy])

    def off_centre(c: _Candidate) -> float:
        return float(np.linalg.norm(intrinsics.project(c.centre_cam[None, :])[0] - centre_px))

    return min(accepted, key=off_centre), "image_centre"


class _Run:
    """One detection: the image at the working resolutions and the noise model for it."""

    def __init__(
        self,
        depth: np.ndarray,
        intrinsics: Intrinsics,
        rays: tuple[np.ndarray, np.ndarray],
        units_m: float,
        params: DetectorParams,
        hint: np.ndarray | None = None,
    ) -> None:
        self.depth = depth
        self.intr = intrinsics
        self.units_m = units_m
        self.p = params
        self.rng = np.random.default_rng(params.seed)
        self.xn, self.yn = rays  # intrinsics.ray_coordinates(np.float32), read-only
        s = _SEARCH_STRIDE
        self.xs, self.ys = self.xn[::s], self.yn[::s]
        self.ws = self._inverse_depth(depth[::s, ::s])
        self.has_depth = bool(self.ws.any())
        # Noise in w (1/m): matching noise, Z16 rounding and wall unevenness (these two grow as
        # w² because they are fixed in depth): tol(w)² = k²·(σ_w² + (q²/12 + flat²)·w⁴).
        sigma_w = params.subpixel_rms_px / (intrinsics.fx * params.baseline_m)
        quant_m = units_m if np.issubdtype(depth.dtype, np.integer) else 0.0
        k2 = params.inlier_sigmas**2
        self.tol_a = np.float32(k2 * sigma_w**2)
        self.tol_b = np.float32(k2 * (quant_m**2 / 12.0 + params.flatness_m**2))
        self.deep_share2 = np.float32((params.rim_deeper_sigmas / params.inlier_sigmas) ** 2)
        self.beside_share2 = np.float32((_BESIDE_NONE_SIGMAS / params.inlier_sigmas) ** 2)
        # Tracking: the previous pose's wall, a hypothesis for the plane RANSAC, and its centre,
        # around which the hole's region is looked for.
        self.hint_plane = None if hint is None else wall_from_pose(hint)
        self.hint_centre = None if hint is None else hint[:3, 3]

    # -- conversions ------------------------------------------------------------------------------
    def _inverse_depth(self, raw: np.ndarray) -> np.ndarray:
        """1/z in 1/m for a block of the input, 0 where there is no (usable) depth."""
        return inverse_depth(raw, self.units_m, self.p.min_range_m, self.p.max_range_m)

    def _tol2(self, wp: np.ndarray) -> np.ndarray:
        # tol_a + tol_b·w⁴, in place on one fresh array (the same products in the same order).
        t = wp * wp
        t *= t
        t *= self.tol_b
        t += self.tol_a
        return t

    # -- step 1: planes ---------------------------------------------------------------------------
    def planes(self) -> Iterator[_Plane]:
        g = _PLANE_STRIDE
        wg = self.ws[::g, ::g]
        gy, gx = np.nonzero(wg > 0.0)
        if gy.size < 30:
            return
        pts = np.column_stack(
            (self.xs[::g][gx], self.ys[::g][gy], np.ones(gy.size, dtype=np.float32))
        ).astype(np.float64)
        wv = wg[gy, gx].astype(np.float64)
        tol2 = self._tol2(wv.astype(np.float32)).astype(np.float64)
        cell = np.full(wg.shape, -1, dtype=np.int64)
        cell[gy, gx] = np.arange(gy.size)
        remaining = np.ones(gy.size, dtype=bool)
        min_support = max(20, int(0.02 * gy.size))
        for _ in range(self.p.max_planes):
            coef = self._ransac(pts, wv, tol2, cell, gy, gx, remaining)
            if coef is None:
                return
            inl = np.zeros(gy.size, dtype=bool)
            for _ in range(2):  # least-squares refit on the inliers, twice
                inl = remaining & ((pts @ coef - wv) ** 2 < tol2)
                if np.count_nonzero(inl) < 3:
                    break
                coef = lstsq_small(pts.compress(inl, axis=0), wv[inl])
            if np.count_nonzero(inl) < 3 or not np.all(np.isfinite(coef)):
                return
            # The noise model (σ_d = 0.08 px) is what a D435 gives on a well-textured wall at
            # working range; closer than about 0.45 m or on a poor surface the matching noise
            # grows. Measure it (MAD of the residuals within 3 tolerances, in model σ) and widen
            # every tolerance on this plane by it, else the wall itself breaks up into "holes".
            resid = pts @ coef - wv
            near = remaining & (resid**2 < 9.0 * tol2)
            z = np.abs(resid[near]) / np.sqrt(tol2[near] / self.p.inlier_sigmas**2)
            scale = float(min(max(1.4826 * median(z), 1.0), _MAX_NOISE_SCALE))
            inl = remaining & (resid**2 < tol2 * scale**2)
            if np.count_nonzero(inl) >= 3:
                coef = lstsq_small(pts.compress(inl, axis=0), wv[inl])
            support = int(np.count_nonzero(inl))
            if support < min_support or not np.all(np.isfinite(coef)):
                return
            if _coherence(gy[inl], gx[inl], wg.shape) < _MIN_COHERENCE:
                return  # points that agree with a plane only by chance: no surface
            yield _Plane(coef, support, scale)
            remaining &= ~inl

    def _ransac(
        self,
        pts: np.ndarray,
        wv: np.ndarray,
        tol2: np.ndarray,
        cell: np.ndarray,
        gy: np.ndarray,
        gx: np.ndarray,
        remaining: np.ndarray,
    ) -> np.ndarray | None:
        idx = np.nonzero(remaining)[0]
        if idx.size < 30:
            return None
        k = self.p.ransac_hypotheses
        hint = self.hint_plane
        used = k
        if hint is not None:
            # Tracking: the previous wall is a hypothesis too, and only as many of the random
            # ones are tried as its support leaves needed (a stale or wrong one: all of them).
            # All k are still drawn: the generator then goes on as it would without the hint.
            r2 = pts[idx] @ hint
            r2 -= wv[idx]
            np.square(r2, out=r2)
            share = np.count_nonzero(r2 < tol2[idx]) / idx.size
            used = ransac_trials(share, 3, k, _MIN_TRACKED_HYPOTHESES)
        anchor = idx[self.rng.integers(0, idx.size, k)]
        # Partners within ±6 grid cells (about ±100 px): nearby points share a plane far more
        # often than random ones when a second surface is in view.
        h, w = cell.shape
        tri = np.empty((k, 3), dtype=np.int64)
        tri[:, 0] = anchor
        for j in (1, 2):
            # (np.clip's bounds as two ufuncs: the same integers, less overhead)
            py = np.minimum(np.maximum(gy[anchor] + self.rng.integers(-6, 7, k), 0), h - 1)
            px = np.minimum(np.maximum(gx[anchor] + self.rng.integers(-6, 7, k), 0), w - 1)
            tri[:, j] = cell[py, px]
        tri = tri[:used]
        ok = np.all(tri >= 0, axis=1)
        ok[ok] &= remaining[tri[ok]].all(axis=1)
        coefs = planes_through(pts, wv, tri[ok])
        if hint is not None:
            coefs = np.vstack((coefs, hint))
        if coefs.shape[0] == 0:
            return None
        # Score on a random subset of the remaining points (the refit uses all of them); all
        # the points are taken as they are (no gather) when none is used yet and they are few.
        pts_s, wv_s, tol2_s = pts, wv, tol2
        if idx.size > 1500:
            sub = idx[self.rng.choice(idx.size, 1500, replace=False)]
            pts_s, wv_s, tol2_s = pts[sub], wv[sub], tol2[sub]
        elif idx.size < remaining.size:
            pts_s, wv_s, tol2_s = pts[idx], wv[idx], tol2[idx]
        # (hypotheses, points), in place: each hypothesis's residuals contiguous for its count.
        resid2 = coefs @ pts_s.T
        resid2 -= wv_s
        np.square(resid2, out=resid2)
        score = np.count_nonzero(resid2 < tol2_s, axis=1)
        return coefs[int(np.argmax(score))]

    # -- step 2: candidates -----------------------------------------------------------------------
    def _plane_w(self, coef: np.ndarray, xn: np.ndarray, yn: np.ndarray) -> np.ndarray:
        a, b, c = (np.float32(v) for v in coef)
        return (a * xn)[None, :] + (b * yn + c)[:, None]

    def _plane_w_at(self, plane: _Plane, row: int, col: int) -> float:
        """The plane's w at one half-resolution pixel."""
        return float(plane.coef @ (float(self.xs[col]), float(self.ys[row]), 1.0))

    def _longest_px(self, w: float) -> float:
        """The longest image extent (px) of a hole's region at inverse depth ``w``: the rim's
        2·r·f/z, widened for what joins it (dropouts, the shadow), and a search pixel each side."""
        return 2.0 * self.p.max_radius_m * self.intr.fx * w * 1.6 + 2 * _SEARCH_STRIDE

    def _search_window(self, wp: np.ndarray) -> tuple[slice, slice]:
        """Where regions are labelled (half-resolution rows, columns): the whole image, or when
        tracking the window around the previous centre's image that holds whole any region
        reaching within the motion margin of it and no longer than a hole's there can be (the
        rest of the tracked region serves the local plane's wall only)."""
        whole = (slice(0, wp.shape[0]), slice(0, wp.shape[1]))
        if self.hint_centre is None:
            return whole
        s = _SEARCH_STRIDE
        u, v = self.intr.project(self.hint_centre[None, :])[0] / s
        row, col = int(v), int(u)
        if not (0 <= row < wp.shape[0] and 0 <= col < wp.shape[1]) or not wp[row, col] > 0.0:
            return whole
        half = (self._longest_px(float(wp[row, col])) + TRACK_MARGIN_PX) / s + 1
        return (
            slice(max(0, int(v - half)), min(wp.shape[0], int(v + half) + 1)),
            slice(max(0, int(u - half)), min(wp.shape[1], int(u + half) + 1)),
        )

    def holes_in(self, plane: _Plane) -> tuple[list[_Candidate], list[_Candidate], bool]:
        """Accepted and rejected candidates on this plane, and whether a hole-sized region
        off the plane touches the image border (or the tracked search window's edge)."""
        s = _SEARCH_STRIDE
        wp = self._plane_w(plane.coef, self.xs, self.ys)
        diff = self.ws - wp
        tol2 = self._tol2(wp)
        tol2 *= np.float32(plane.noise_scale**2)
        near = diff * diff < tol2
        wall = vote_wall(near & (wp > 0.0), self.ws > 0.0, self.p.wall_votes)
        in_front = ~near  # off the plane (diff² >= tol²: both finite) ...
        in_front &= diff > 0.0  # ... and nearer than it
        # Regions are labelled in the search window: the whole image, or when tracking only
        # where the previous hole's region can lie (one that crosses its edge counts as cut).
        look = self._search_window(wp)
        off0, off1 = look[0].start, look[1].start
        labels, count = label4(~wall[look])
        if count == 0:
            return [], [], False
        sizes = np.bincount(labels.ravel(), minlength=count + 1)
        # (a boolean index of a 2-D array costs several times a 1-D compress: the same labels)
        front = in_front[look].ravel()
        front_counts = np.bincount(labels.ravel().compress(front), minlength=count + 1)
        boxes = ndimage.find_objects(labels)
        hs, ws_ = labels.shape
        fx = self.intr.fx
        accepted: list[_Candidate] = []
        rejected: list[_Candidate] = []
        regions: list[int] = []
        cut = False
        for i in np.nonzero((sizes >= 3) & (sizes <= wall.size // 4))[0].tolist():
            if i == 0:
                continue
            box = boxes[i - 1]
            cy = (box[0].start + box[0].stop - 1) // 2 + off0
            cx = (box[1].start + box[1].stop - 1) // 2 + off1
            w_c = float(wp[cy, cx])
            if w_c <= 0.0:
                continue
            # The rim's image is an ellipse whose long axis is about 2·r·f/z pixels.
            long_px = max(box[0].stop - box[0].start, box[1].stop - box[1].start) * s
            lo_px = 2.0 * self.p.min_radius_m * fx * w_c - 2 * s
            if not lo_px <= long_px <= self._longest_px(w_c):
                continue
            if box[0].start == 0 or box[1].start == 0 or box[0].stop == hs or box[1].stop == ws_:
                cut = True
                continue
            if front_counts[i] > 0.3 * sizes[i]:
                continue  # something in front of the wall, not a hole in it
            regions.append(int(i))
        largest = set(sorted(regions, key=lambda j: -sizes[j])[:_MAX_CANDIDATES])
        for label in (j for j in regions if j in largest):  # in label order, as RANSAC draws
            box = boxes[label - 1]
            at = (
                slice(box[0].start + off0, box[0].stop + off0),
                slice(box[1].start + off1, box[1].stop + off1),
            )
            cand = self._fit_candidate(plane, labels[box] == label, at, wall)
            if cand is not None:
                (accepted if cand.reason is None else rejected).append(cand)
        return accepted, rejected, cut

    # -- step 3: one candidate at full resolution -------------------------------------------------
    def _fit_candidate(
        self, plane: _Plane, found: np.ndarray, box: tuple[slice, slice], wall: np.ndarray
    ) -> _Candidate | None:
        """The candidate whose half-resolution pixels in ``box`` (of the image) are ``found``."""
        s = _SEARCH_STRIDE
        hs, ws_ = wall.shape
        bh, bw = box[0].stop - box[0].start, box[1].stop - box[1].start
        # Local plane: wall pixels in a window reaching 1.5 box sizes, and at least
        # _LOCAL_PLANE_M, beyond the candidate (the normal's error falls with the window's size).
        cy = (box[0].start + box[0].stop - 1) // 2
        cx = (box[1].start + box[1].stop - 1) // 2
        reach = int(_LOCAL_PLANE_M * self.intr.fx * float(self._plane_w_at(plane, cy, cx)) / s)
        my, mx = max(bh * 3 // 2, reach, 4), max(bw * 3 // 2, reach, 4)
        win = (
            slice(max(box[0].start - my, 0), min(box[0].stop + my, hs)),
            slice(max(box[1].start - mx, 0), min(box[1].stop + mx, ws_)),
        )
        scale2 = np.float32(plane.noise_scale**2)
        coef, inliers, rms_m = self._local_plane(win, wall[win], scale2)
        if coef is None:
            return None
        # Full-resolution window around the candidate, one search pixel of margin and more.
        pad = s + 2
        h, w = self.depth.shape
        v0, v1 = max(box[0].start * s - pad, 0), min(box[0].stop * s + pad, h)
        u0, u1 = max(box[1].start * s - pad, 0), min(box[1].stop * s + pad, w)
        w_roi = self._inverse_depth(self.depth[v0:v1, u0:u1])
        wp = self._plane_w(coef, self.xn[u0:u1], self.yn[v0:v1])
        diff = w_roi - wp
        # Deeper than the wall (diff < 0) is judged more strictly than in front of it: just
        # inside the rim a thick wall shows its bore, a few mm deeper than the surface and
        # growing away from the rim; a loose limit would call its first pixels wall and pull
        # the rim inwards on that side.
        tol2 = self._tol2(wp) * scale2
        tol2_plain = tol2
        no_depth = w_roi == 0.0
        # A depth edge seen: depth, and off the wall by more than its full tolerance.
        off_wall = ~no_depth & (diff * diff >= tol2)
        # Next to no depth (the stereo shadow inside a rim, nothing behind the hole) the mixed
        # pixels that fatten the wall into the hole lie within a few cm of it and nothing there
        # votes against them: a pixel there is wall only within a tighter band.
        beside_none = _beside(no_depth) & ~no_depth
        tol2 = np.where(beside_none, tol2 * np.float32(self.beside_share2), tol2)
        near_wall = (diff * diff < tol2) & (wp > 0.0)
        wall_f = near_wall & ((diff >= 0.0) | (diff * diff < self.deep_share2 * tol2))
        # The vote fixes mixed pixels, but must not undo the stricter limit for the bore: a
        # pixel a little deeper than the wall stays not-wall (that is the rim's first bore).
        wall_f = vote_wall(wall_f, ~no_depth, self.p.wall_votes) & ~(near_wall & ~wall_f)
        lab_f, n_f = label4(~wall_f)
        if n_f == 0:
            return None
        # The full-resolution region that the half-resolution candidate falls on.
        cand_v, cand_u = np.nonzero(found)
        fv = (cand_v + box[0].start) * s - v0
        fu = (cand_u + box[1].start) * s - u0
        hits = lab_f[fv, fu]
        hits = hits[hits > 0]
        if hits.size == 0:
            return None
        # Wall-like mixed pixels inside the hole leave islands in the region: they are not rim.
        region = fill_holes(lab_f == np.bincount(hits).argmax())
        inner = interior(region, w_roi, tol2_plain)
        edge_u, edge_v, unseen, side = rim_edges(region, inner, ~no_depth, off_wall)
        if np.count_nonzero(side >= 0) < self.p.min_rim_points:
            return None  # a region of a few pixels: no rim to fit
        # Pixels with depth deeper than the wall in the hole's region or its mixed band outside:
        # evidence of a depth edge beside the rim's edge points themselves (_fit_circle).
        band = dilate_square(region, _MIXED_BAND_PX)
        band &= off_wall
        deep_in_band = int(np.count_nonzero(band & (diff < 0.0)))
        cand = self._fit_circle(
            coef, inliers, rms_m, edge_u + u0, edge_v + v0, unseen, side, deep_in_band
        )
        if cand.reason is None:
            # A pixel nearer than the minimum range (or beyond the maximum) reads no depth: the
            # test looks only as far off the wall as both sides can show, so that a blob's
            # outliers stay symmetric. The detector's range (0.15 m), a little nearer than a
            # D435's f·B/126 ≈ 0.17 m (the synthetic camera's too); taking 0.3 m here cost 2-5 %
            # found on bench_vision's target sets (docs/vision.md, honest invalid patches).
            room = np.minimum(
                np.float32(1.0 / self.p.min_range_m) - wp,
                wp - np.float32(1.0 / self.p.max_range_m),
            )
            band &= np.abs(diff) < room
            band &= ~_out_of_the_window(off_wall)
            if not _deeper_beyond_chance(-diff[band]):
                cand = replace(cand, reason="no_depth_edge")
        if cand.reason is None:
            # A wall quieter than the model (ideal frames) is judged by the model: its tolerance
            # scaled down would call the rounding of a flat wall "deeper".
            tol2_vote = self._tol2(wp) * max(scale2, np.float32(1.0))
            area = self._region_centre(cand, coef, w_roi, wp, tol2_vote, u0, v0)
            footprint = float(cand.centre_cam[2]) / self.intr.fx
            area_centre, area_sigma_px = (None, math.inf) if area is None else area
            check = cross_check(
                cand.centre_cam, cand.rim_sigma_px, area_centre, area_sigma_px, footprint
            )
            known = _ramp(-check.sigma_m, -_SIGMA_BAD_M, -_SIGMA_GOOD_M)
            # The rim's ramps (near its checks' limits: a ragged or partly seen rim) doubt the
            # rim fit's centre, and the reported centre only by the rim fit's share of it: where
            # the area fit pins it (a small rim half in a dropout, 0.6-1.2 m) their doubt is in
            # the rim's sigma, hence in that share, not in the area's centre. The checks
            # themselves still reject (a blob that is no round hole is never a candidate).
            rim_doubt = cand.quality.score**check.rim_weight
            score = rim_doubt * check.trust * known
            cand = replace(
                cand, centre_cam=check.centre, quality=replace(cand.quality, score=score)
            )
        return cand

    def _region_centre(
        self,
        cand: _Candidate,
        coef: np.ndarray,
        w_roi: np.ndarray,
        wp: np.ndarray,
        tol2: np.ndarray,
        u0: int,
        v0: int,
    ) -> tuple[np.ndarray, float] | None:
        """The hole's centre from its pixels' votes (vision/hole_region.py) around the rim fit's,
        and its standard error in pixels; None when they do not pin one."""
        diff = w_roi - wp
        valid = w_roi > 0.0
        deep = valid & (diff < 0.0) & (diff * diff >= tol2)
        wall = valid & (diff * diff < tol2)  # within the wall's noise: where the strip ends
        shadow = stereo_shadow(deep, w_roi, wp, self.intr.fx * self.p.baseline_m, wall)
        vy, vx = np.nonzero(valid | shadow)  # other pixels without depth do not vote
        # Each pixel's ray onto the local plane, relative to the rim fit's centre: column by
        # column (an (n, 3) broadcast costs twice as much), the same values.
        rays = np.empty((vx.size, 3))
        rays[:, 0] = self.xn[u0 + vx]
        rays[:, 1] = self.yn[v0 + vy]
        rays[:, 2] = 1.0
        w_rays = rays @ coef
        rel = np.empty_like(rays)
        for k in range(3):
            np.divide(rays[:, k], w_rays, out=rel[:, k])
            rel[:, k] -= cand.centre_cam[k]
        e1, e2 = _plane_axes(cand.normal)
        far_dir, _ = _bore_side(cand.normal, cand.centre_cam, e1, e2)
        footprint = float(cand.centre_cam[2]) / self.intr.fx
        fit = region_circle(
            np.column_stack((rel @ e1, rel @ e2)),
            (deep | shadow)[vy, vx],
            cand.radius_m,
            footprint,
            far_dir,
            cand.bore_m,
        )
        if fit is None:
            return None
        return cand.centre_cam + fit.dx_m * e1 + fit.dy_m * e2, fit.sigma_m / footprint

    def _local_plane(
        self, win: tuple[slice, slice], wall_win: np.ndarray, scale2: np.float32
    ) -> tuple[np.ndarray | None, int, float]:
        # Wall pixels with depth (the vote also calls speckle inside the wall "wall").
        ws_win = self.ws[win]
        mask = ws_win > 0.0
        mask &= wall_win
        vy, vx = np.nonzero(mask)
        if vy.size < 20:
            return None, 0, 0.0
        if vy.size > _LOCAL_PLANE_MAX_POINTS:
            # An evenly spread subset: the normal's error falls with the window's extent far
            # more than with the number of points in it (and each point costs time).
            keep = slice(None, None, vy.size // _LOCAL_PLANE_MAX_POINTS + 1)
            vy, vx = vy[keep], vx[keep]
        # The rows (xn, yn, 1) in float64, gathered straight into their columns.
        a = np.empty((vy.size, 3))
        a[:, 0] = self.xs[win[1]][vx]
        a[:, 1] = self.ys[win[0]][vy]
        a[:, 2] = 1.0
        wv = ws_win[vy, vx].astype(np.float64)
        inl = np.ones(vy.size, dtype=bool)
        count = vy.size
        for refit in (False, True):
            # The first fit takes every point (no copy), the second the first's inliers.
            ai, wi = (a.compress(inl, axis=0), wv[inl]) if refit else (a, wv)
            coef = solve_small(ai.T @ ai, ai.T @ wi)  # normal equations: 3x3
            wa = a @ coef
            resid = wa - wv
            tol2 = self._tol2(np.abs(wa))
            tol2 *= scale2
            inl = np.square(resid) < tol2
            count = int(np.count_nonzero(inl))
            if count < 20:
                return None, 0, 0.0
        # Distance from the plane n·p = d (n = coef/|coef|, d = 1/|coef|) of p = r/w:
        # n·p − d = (w_plane − w)/(w·|coef|). Its mean square as np.mean takes it (one sum).
        dist = resid[inl] / (wv[inl] * norm3(coef))
        return coef, count, math.sqrt(float(np.add.reduce(dist * dist)) / count)

    def _fit_circle(
        self,
        coef: np.ndarray,
        plane_inliers: int,
        plane_rms_m: float,
        edge_u: np.ndarray,
        edge_v: np.ndarray,
        unseen: np.ndarray,
        side: np.ndarray,
        deep_in_band: int,
    ) -> _Candidate:
        norm = norm3(coef)
        normal = coef / norm  # into the wall: n·p = d > 0 for the wall in front of the camera
        rays = np.column_stack(
            (
                (edge_u - self.intr.ppx) / self.intr.fx,
                (edge_v - self.intr.ppy) / self.intr.fy,
                np.ones(edge_u.size),
            )
        )
        points = rays / (rays @ coef)[:, None]  # each rim ray meets the local plane
        foot = normal / norm
        e1, e2 = _plane_axes(normal)
        rel = points - foot
        q = np.column_stack((rel @ e1, rel @ e2))
        # Pixel footprint on the wall at the candidate, widened by the viewing obliquity.
        mid = points.mean(axis=0)
        depth_along_n = float(normal @ mid)
        cos_view = abs(depth_along_n) / norm3(mid)
        footprint = float(mid[2]) / self.intr.fx / max(cos_view, 0.5)
        far_dir, tan_view = _bore_side(normal, mid, e1, e2)
        # The bore's inward pull s is at most what a wall of _MAX_WALL_M shows at this obliquity.
        bore_max_m = _MAX_WALL_M * tan_view
        # The wall's edge points find the rim; the interior's (against mixed pixels, inside the
        # rim by as much as the wall's lie outside it) then take the band's bias out of it.
        wall = side >= 0
        q_inner, q = q.compress(~wall, axis=0), q.compress(wall, axis=0)
        unseen, side = unseen[wall], side[wall]
        start, inl = robust_circle(q, unseen, footprint, far_dir, bore_max_m, self.rng)
        empty = HoleQuality(0.0, plane_inliers, plane_rms_m, 0.0, math.inf, 0)
        if start is None:
            return _Candidate(mid, normal, 0.0, empty, "too_few_rim_points")
        circle, inl = refine_across_band(
            q, unseen, side, inl, q_inner, start, far_dir, footprint, bore_max_m
        )
        cx, cy, radius, bore_m, _ = circle
        q_inl = q.compress(inl, axis=0)  # (boolean row indexing costs several times more)
        resid = circle_residuals(q_inl, circle, far_dir, side[inl])
        rms_m = float(np.sqrt(np.mean(resid**2)))
        ang = np.arctan2(q_inl[:, 1] - cy, q_inl[:, 0] - cx)
        bins = distinct_count(((ang + np.pi) / (2 * np.pi) * RIM_BINS).astype(int) % RIM_BINS)
        rim_fraction = bins / RIM_BINS
        n_in = int(np.count_nonzero(inl))
        # An edge point with no depth on its hole side, outside the circle, is where a dropout
        # (or a shadow) hides the rim: the rim is not seen there, which the rim fraction already
        # says; it does not contradict the circle.
        res_all = circle_residuals(q, circle, far_dir, side)
        hidden = ~inl & unseen & (res_all > 0.0)
        seen_out = ~inl & ~unseen & (res_all > 0.0)
        share = n_in / max(1, len(q) - int(np.count_nonzero(hidden)))
        score = _score(rim_fraction, rms_m / footprint, n_in, share, self.p)
        # The centre's predicted standard error (px): rms·sqrt(2/n) for a whole rim of n
        # independent points, growing as 1/fraction² when only an arc is seen
        # (vision/cross_check.py weighs it). The points are not independent: a stretch of mixed
        # pixels or a dropout's edge moves a whole arc of them off the circle together, and a
        # centre pulled along that arc leaves runs of like-signed residuals around the rim. n is
        # the effective number of independent points those runs leave (_effective_points).
        # The misfit is the inliers' rms together with the edge points outside the circle that
        # no dropout explains (depth on their hole side: a depth edge seen where the circle says
        # wall): a fit that left out a whole arc of them (1.0 m, 0.19 m off-axis: 100° of the
        # image-right rim 2-4 px outside, the centre 3.6 px off) is not known to its inliers' rms.
        n_eff = _effective_points(resid, ang)
        misfit_m = math.sqrt(
            (float(resid @ resid) + float(np.sum(np.square(res_all[seen_out]))))
            / (n_in + int(np.count_nonzero(seen_out)))
        )
        rim_sigma_px = misfit_m / footprint * math.sqrt(2.0 / n_eff)
        rim_sigma_px /= max(rim_fraction, 1e-3) ** 2
        if far_dir is not None:
            # Seen obliquely, a bore pulls the rim in on the far side by s, 0 to bore_max_m, and
            # the rim hardly pins s: the centre moves along the far side by about half of what s
            # is off. s's prior spread, bore_max_m/sqrt(12), carried to the centre (what the rim
            # narrows it to is less). Before, half the whole pull where s came out 0 (1.0 m,
            # 0.19 m off-axis: the rim fit 2 mm off with s at 0), nothing elsewhere.
            rim_sigma_px = math.hypot(rim_sigma_px, 0.5 * bore_max_m / math.sqrt(12.0) / footprint)
        quality = HoleQuality(score, plane_inliers, plane_rms_m, rim_fraction, rms_m, n_in)
        centre = foot + cx * e1 + cy * e2
        reason = None
        if n_in < self.p.min_rim_points:
            reason = "too_few_rim_points"
        elif not (
            self.p.min_radius_m - _RADIUS_IN_PX * footprint
            <= radius
            <= self.p.max_radius_m + _RADIUS_OUT_PX * footprint
        ):
            reason = "radius_out_of_range"
        elif rim_fraction <= self.p.min_rim_fraction:
            reason = "rim_mostly_hidden"
        elif rms_m >= self.p.max_rim_rms_px * footprint or share <= self.p.min_rim_inlier_share:
            reason = "rim_not_circular"
        elif (
            float(np.mean(~unseen[inl])) < self.p.min_depth_edge_share
            and deep_in_band < self.p.min_depth_edge_share * n_in
        ):
            # With nothing behind the hole far away, the rim's few mixed pixels rarely sit on
            # an edge point's hole side: 0-1 of 30-45 edge points seen at 1.2 m, 10 mm, though
            # in most such views 3-20 mixed pixels deeper than the wall lie in the band (their
            # depths span the wall to 6 cm behind it). Whether they are more than a blob's
            # border outliers is _deeper_beyond_chance's to judge.
            reason = "no_depth_edge"
        return _Candidate(
            centre,
            normal,
            radius,
            quality,
            reason,
            bore_m if far_dir is not None else 0.0,
            rim_sigma_px,
        )


def _plane_axes(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the plane with this normal (the rim is fitted in them)."""
    e1 = cross3(normal, (0.0, 1.0, 0.0) if abs(normal[1]) < 0.9 else (1.0, 0.0, 0.0))
    e1 /= norm3(e1)
    return e1, cross3(normal, e1)


def _bore_side(
    normal: np.ndarray, mid: np.ndarray, e1: np.ndarray, e2: np.ndarray
) -> tuple[np.ndarray | None, float]:
    """Where the bore shows, and tan of the viewing angle. Seen obliquely, a thick wall shows its
    bore on the rim's far side (the way the line of sight runs on along the wall); those first
    bore pixels lie within the noise of the wall and pull the rim in there by
    s·max(0, cos(θ − θ_far)). Returns the far side's unit direction in (e1, e2), None below
    _MIN_BORE_TAN (then the term is not fitted)."""
    depth_along_n = float(normal @ mid)
    lateral = mid - depth_along_n * normal
    far = np.array([lateral @ e1, lateral @ e2])
    far_len = norm3(far)
    tan_view = far_len / max(depth_along_n, 1e-9)
    return (far / far_len if tan_view > _MIN_BORE_TAN else None), tan_view


def _deeper_beyond_chance(behind_w: np.ndarray) -> bool:
    """Whether the off-wall pixels around a candidate lie behind the wall beyond chance
    (``behind_w``: how far each lies behind it in 1/z, 1/m; < 0 in front). Through a hole
    everything off the wall lies behind it: the surface behind, the bore, and the rim's mixed
    pixels, whose depths lie between the wall and what is behind (up to a few cm nearer than
    the wall). A round blob of no depth in the wall (low texture, a specular spot) keeps, on its
    border, depths with a wrong disparity of either sign, in 1/z as in disparity: as many in
    front as behind, and as far. Wilcoxon's signed-rank test of that symmetry, one-sided: the
    tail P(W+ >= w+) below _DEPTH_EDGE_ALPHA. The ranks weigh what a count of signs cannot: a
    hole's pixels behind reach to the surface behind, its few in front a few cm. A blob whose
    outline lies mostly in front (something nearer than the minimum range) fails all the more."""
    n = int(behind_w.size)
    if n == 0:
        return False
    ranks = np.empty(n)
    ranks[np.argsort(np.abs(behind_w), kind="stable")] = np.arange(1, n + 1)
    w_plus = int(ranks[behind_w > 0.0].sum())
    if n <= _EXACT_RANKS_MAX:
        tail = float(_signed_rank_tails(n)[w_plus])
    else:
        mean = n * (n + 1) / 4.0
        sd = math.sqrt(n * (n + 1) * (2 * n + 1) / 24.0)
        tail = 0.5 * math.erfc((w_plus - 0.5 - mean) / (sd * math.sqrt(2.0)))
    return tail < _DEPTH_EDGE_ALPHA


@lru_cache(maxsize=_EXACT_RANKS_MAX)
def _signed_rank_tails(n: int) -> np.ndarray:
    """P(W+ >= w) for w = 0 .. n(n+1)/2 under the symmetric null: the number of subsets of the
    ranks 1..n with each sum (their generating polynomial), summed from the top, over 2^n."""
    ways = np.zeros(n * (n + 1) // 2 + 1)
    ways[0] = 1.0
    for r in range(1, n + 1):
        ways[r:] = ways[r:] + ways[:-r]
    tails = np.cumsum(ways[::-1])[::-1] / 2.0**n
    tails.setflags(write=False)
    return tails


def _out_of_the_window(off_wall: np.ndarray) -> np.ndarray:
    """The off-wall pixels of a candidate's window connected, through off-wall pixels, to its
    edge: a surface that goes on out of the window, e.g. the background beyond the wall's own
    outline, not one seen through this rim. A hole's surface behind shows only inside its rim,
    and its mixed pixels lie within a few pixels of it; but the window reaches only 4 px beyond
    the half-resolution candidate's box, 2 px beyond the full-resolution rim at worst, and a
    chain of mixed pixels can touch its edge there (bench_vision --full: 2 of 950 frames lost,
    a surface 5 cm behind). A blob of no depth a pixel or two from the wall's outline takes the
    background in (bench_vision --hostile: at 1-1.5 m the 2 m wall's outline is in view), and
    its pixels behind the wall would otherwise say "a depth edge" beyond chance."""
    labels, count = label4(off_wall)
    if count == 0:
        return off_wall
    edge = np.concatenate((labels[0], labels[-1], labels[:, 0], labels[:, -1]))
    out = np.zeros(count + 1, dtype=bool)
    out[edge] = True
    out[0] = False
    return out[labels]


def _beside(mask: np.ndarray) -> np.ndarray:
    """Pixels with a 4-neighbour in ``mask`` (or in it)."""
    out = mask.copy()
    out[1:, :] |= mask[:-1, :]
    out[:-1, :] |= mask[1:, :]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    return out


def _coherence(gy: np.ndarray, gx: np.ndarray, shape: tuple[int, int]) -> float:
    """Share of a plane's grid inliers with at least two inlier 4-neighbours: about 1 for a
    surface (all but its outline), about 0 for points scattered over the image by chance."""
    m = np.zeros(shape, dtype=bool)
    m[gy, gx] = True
    nbrs = np.zeros(shape, dtype=np.int8)
    nbrs[1:, :] += m[:-1, :]
    nbrs[:-1, :] += m[1:, :]
    nbrs[:, 1:] += m[:, :-1]
    nbrs[:, :-1] += m[:, 1:]
    return float(np.count_nonzero(m & (nbrs >= 2))) / max(1, gy.size)


def _effective_points(resid: np.ndarray, ang: np.ndarray) -> float:
    """How many independent points the rim residuals ``resid`` (at angles ``ang``, rad) are
    worth: n·(1 − ρ)/(1 + ρ), ρ the correlation of neighbours around the rim (lag 1, the ring
    closed, about their mean: an offset all round is the radius's, not the centre's), the
    variance of a mean of n AR(1) samples; n for ρ ≤ 0, at least 1."""
    n = resid.size
    if n < 3:
        return float(max(n, 1))
    r = resid[np.argsort(ang)]
    r = r - r.mean()
    power = float(r @ r)
    if power <= 0.0:
        return float(n)
    rho = float(r @ np.roll(r, 1)) / power
    return max(1.0, n * (1.0 - rho) / (1.0 + rho)) if rho > 0.0 else float(n)


def _score(
    rim_fraction: float, rms_px: float, rim_points: int, inlier_share: float, p: DetectorParams
) -> float:
    """The rim's part of the quality, in [0, 1]: each check's figure pulls it down linearly over
    the last stretch before its rejection limit (rim fraction, RMS, inlier share, rim points), so
    a find near any limit says so; at a limit it is 0 (and rejected anyway). How well the centre
    is known (the score's core) is judged after the cross-check, on the centre reported."""
    return (
        _ramp(rim_fraction, p.min_rim_fraction, p.min_rim_fraction + 0.15)
        * _ramp(-rms_px, -p.max_rim_rms_px, -0.7)
        * _ramp(rim_points, p.min_rim_points, 2 * p.min_rim_points)
        * _ramp(inlier_share, p.min_rim_inlier_share, p.min_rim_inlier_share + 0.1)
    )


def _ramp(x: float, bad: float, good: float) -> float:
    """0 at ``bad``, 1 at ``good`` and beyond, linear between."""
    return min(max((x - bad) / (good - bad), 0.0), 1.0)
