"""Two independent estimates of the hole's centre, and what their disagreement says (pure).

The rim fit (vision/rim_circle.py) takes the centre from the edge points along the rim; the area
fit (vision/hole_region.py) from the votes of the hundreds of pixels around it. Their errors come
from different things: the rim fit's run along whole arcs of the rim (a dropout beside the stereo
shadow, a ragged stretch of mixed pixels), the area fit's from the pixel grid quantising the
disc's edge and from how the shadow strip is modelled.

- On a small rim (radius under _AREA_RIM_PX pixels) the rim has too few edge points for its
  arcs' errors to average out, and the area is the better estimate: it is used. Not blindly:
  where the two disagree the area can be the one far off (10 mm with nothing behind at
  0.9-1.2 m, bench_vision --seed 2: the area 5-9 mm off, the rim fit 0.3-5.8 mm, 1.8-2.9 px
  apart, and four confident wrong finds), so the doubt below holds for it too.
- On a larger rim the rim fit is the better one where both are fine (0.3-0.4 m: the area's centre
  took the insertion's entry error from 0.12 to 0.65 mm), but neither is reliably better where
  they disagree (bench_vision's realistic set: either one 2-5 mm off). A disagreement between
  two independent estimates is *doubt*: the rim fit's centre is kept and the quality score is
  lowered, from 1 at _AGREE_PX apart down to 0 at _DISAGREE_PX, so the service does not act on
  it confidently (and the worst are not used at all).
"""

from __future__ import annotations

import numpy as np

# Below this rim radius (px) the area's centre replaces the rim fit's (few edge points, whose
# errors run along whole arcs; the area's tails are shorter there: docs/vision.md).
_AREA_RIM_PX = 10.0
# Two estimates this far apart (px on the wall) or closer agree: noise of each, about 0.3 px
# apiece on realistic frames, in quadrature and some. Doubt grows linearly to _DISAGREE_PX,
# where the score is 0; it crosses the service's min_quality (0.5) half-way, at 1.75 px.
_AGREE_PX = 1.0
_DISAGREE_PX = 2.5


def cross_check(
    rim_centre: np.ndarray, area_centre: np.ndarray | None, radius_m: float, footprint_m: float
) -> tuple[np.ndarray, float]:
    """The centre to report and the factor (in [0, 1]) on the quality score.

    ``rim_centre``, ``area_centre``: the two estimates (camera frame, metres; None: the area fit
    did not pin one); ``radius_m``: the rim's radius; ``footprint_m``: a pixel's size on the
    wall at the hole."""
    if area_centre is None:
        return rim_centre, 1.0
    apart_px = float(np.linalg.norm(area_centre - rim_centre)) / footprint_m
    trust = min(max(1.0 - (apart_px - _AGREE_PX) / (_DISAGREE_PX - _AGREE_PX), 0.0), 1.0)
    return (area_centre if radius_m < _AREA_RIM_PX * footprint_m else rim_centre), trust
