"""Tracking: where to search first for the hole found a frame ago (pure).

With a recent pose the hole can only have moved a few pixels between frames (at 30 fps and
0.25 m/s about 10 px at 0.6 m), so the detector runs first on the region around its image: a
tenth of the frame at the working distance, a few milliseconds instead of the full frame.
"""

from __future__ import annotations

import numpy as np

from fvs_rsi.vision.intrinsics import Intrinsics

# The region's margin for the motion between frames, its smallest half-size, and the share of
# the image above which it is not worth it (the full frame is searched).
_TRACK_MARGIN_PX = 24.0
_TRACK_MIN_HALF_PX = 48.0
_TRACK_MAX_SHARE = 0.6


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
    half = reach_m * px_per_m + _TRACK_MARGIN_PX
    half = max(half, _TRACK_MIN_HALF_PX)
    u0, u1 = max(0, int(u - half)), min(intrinsics.width, int(u + half) + 1)
    v0, v1 = max(0, int(v - half)), min(intrinsics.height, int(v + half) + 1)
    if u1 - u0 < 2 * _TRACK_MIN_HALF_PX or v1 - v0 < 2 * _TRACK_MIN_HALF_PX:
        return None  # the previous hole is (nearly) out of the image
    if (u1 - u0) * (v1 - v0) > _TRACK_MAX_SHARE * intrinsics.width * intrinsics.height:
        return None
    return (v0, v1), (u0, u1)
