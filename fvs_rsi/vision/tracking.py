"""Tracking: where to search first for the hole found a frame ago (pure).

With a recent pose the hole can only have moved a few pixels between frames (at 30 fps and
0.25 m/s about 10 px at 0.6 m), so the detector runs first on the region around its image: a
tenth of the frame at the working distance, a few milliseconds instead of the full frame.

There the previous pose's wall is also a hypothesis for the wall's RANSAC (``wall_from_pose``),
and its support bounds how many random ones are tried (``ransac_trials``): a hint only adds a
hypothesis, and cuts the count only when it is itself well supported, so a stale or wrong one
leaves the search as it was.
"""

from __future__ import annotations

import math

import numpy as np

from fvs_rsi.vision.intrinsics import Intrinsics

# The region's margin for the motion between frames, its smallest half-size, and the share of
# the image above which it is not worth it (the full frame is searched).
TRACK_MARGIN_PX = 24.0
_TRACK_MIN_HALF_PX = 48.0
_TRACK_MAX_SHARE = 0.6


# The RANSACs' confidence that at least one of their samples is all inliers.
_RANSAC_CONFIDENCE = 0.999


def ransac_trials(inlier_share: float, sample_size: int, most: int, least: int) -> int:
    """How many random samples of ``sample_size`` points a RANSAC needs when the best hypothesis
    so far holds ``inlier_share`` of the points: the textbook bound log(1 − p)/log(1 − ε^m)
    (Fischler and Bolles; Hartley and Zisserman 4.7.1) for p = 0.999, which a better hypothesis
    can only lower. Clamped to [least, most]; ``most`` (the fixed count) when ε is not in (0, 1]
    (no hypothesis, or a non-finite share)."""
    if not 0.0 < inlier_share <= 1.0:
        return most
    all_in = inlier_share**sample_size
    if all_in >= 1.0:
        return least
    needed = math.log(1.0 - _RANSAC_CONFIDENCE) / math.log1p(-all_in)
    return int(min(max(math.ceil(needed), least), most))


def wall_from_pose(t_cam_hole: np.ndarray) -> np.ndarray | None:
    """The wall of a hole at ``t_cam_hole`` (camera frame, metres) as the detector's plane in
    inverse depth, w = a·xn + b·yn + c (1/m): the plane n·p = n·c (n the hole's axis, c its
    centre) holds p = r/w for the ray r = (xn, yn, 1) where w = (n/(n·c))·r, whichever way n
    points. None when the camera lies in that plane (n·c = 0: no wall to see)."""
    normal, centre = t_cam_hole[:3, 2], t_cam_hole[:3, 3]
    d_m = float(normal @ centre)
    if not abs(d_m) > 1e-6:
        return None
    return normal / d_m


def tracking_roi(
    previous: np.ndarray, intrinsics: Intrinsics, reach_m: float
) -> tuple[tuple[int, int], tuple[int, int]] | None:
    """The image rows (v0, v1) and columns (u0, u1) to search first when the hole was at
    ``previous`` (T_cam_hole) a frame ago: ``reach_m`` around its centre (the rim and the wall
    the local plane takes around it), plus a margin for the motion between frames. None when
    it is not ahead of the camera or the region would be most of the image anyway."""
    centre = previous[:3, 3]
    z = float(centre[2])
    if not z > 0.05:
        return None
    u, v = intrinsics.project(centre[None, :])[0]
    px_per_m = intrinsics.fx / z
    half = reach_m * px_per_m + TRACK_MARGIN_PX
    half = max(half, _TRACK_MIN_HALF_PX)
    u0, u1 = max(0, int(u - half)), min(intrinsics.width, int(u + half) + 1)
    v0, v1 = max(0, int(v - half)), min(intrinsics.height, int(v + half) + 1)
    if u1 - u0 < 2 * _TRACK_MIN_HALF_PX or v1 - v0 < 2 * _TRACK_MIN_HALF_PX:
        return None  # the previous hole is (nearly) out of the image
    if (u1 - u0) * (v1 - v0) > _TRACK_MAX_SHARE * intrinsics.width * intrinsics.height:
        return None
    return (v0, v1), (u0, u1)
