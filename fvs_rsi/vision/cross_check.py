"""Two independent estimates of the hole's centre, and what their disagreement says (pure).

The rim fit (vision/rim_circle.py) takes the centre from the edge points along the rim; the area
fit (vision/hole_region.py) from the votes of the hundreds of pixels around it. Their errors come
from different things: the rim fit's run along whole arcs of the rim (a dropout beside the stereo
shadow, a ragged stretch of mixed pixels), the area fit's from the pixel grid quantising the
disc's edge and from how the shadow strip is modelled.

- The centre reported is a weighted mean of the two: the area's alone on rims up to
  _AREA_RIM_PX (few edge points there), its weight falling to one half at _MEAN_RIM_PX and
  beyond. Neither is reliably the better one: on bench_vision's realistic frames (seeds 1 and
  2, 800 finds) either was the one 2-9 mm off; by rim size, the equal mean's median error was
  within 0.05 px of the better one's at every size (0.46 / 0.34 / 0.37 / 0.35 / 0.32 / 0.30 /
  0.39 / 0.41 px for rims of 0-7 / 7-10 / 10-13 / 13-16 / 16-20 / 20-25 / 25-35 / 35-80 px) and
  its worst well under either's (1.5 px against 2.6 px from the rim fit at 13-16 px). Swapping
  in the area's centre where the two disagree instead took the insertion's entry error from
  0.12 to 0.65 mm (defaults without flying pixels); the rim fit's alone left 2-3 mm confident
  errors at 0.5-0.8 m on realistic frames.
- A disagreement between the two is *doubt*: the quality score is lowered, from 1 at _AGREE_PX
  apart down to 0 at _DISAGREE_PX, so the service does not act on it confidently (and the worst
  are not used at all): on small rims with nothing behind at 0.9-1.2 m the area was 5-9 mm off
  and 1.8-2.9 px from the rim fit (bench_vision --seed 2: three confident wrong finds on main).
"""

from __future__ import annotations

import numpy as np

# Two estimates this far apart (px on the wall) or closer agree: noise of each, about 0.3 px
# apiece on realistic frames, in quadrature and some. Doubt grows linearly to _DISAGREE_PX,
# where the score is 0; it crosses the service's min_quality (0.5) half-way, at 1.75 px.
_AGREE_PX = 1.0
_DISAGREE_PX = 2.5
# Up to this rim radius (px) the area's centre is reported alone: few edge points, whose errors
# run along whole arcs (a confident 2.2 mm at 1.0 m with the mean, 1.9 mm with the area alone:
# tests/vision/test_detector.py::test_far_range_realistic_never_confidently_wrong). The area's
# weight then falls linearly to one half at _MEAN_RIM_PX (bench_vision, seeds 1 and 2, the best
# weight by rim size: 0.75 at 10-16 px, 0.5 at 16-25 px, in worst and in median error).
_AREA_RIM_PX = 10.0
_MEAN_RIM_PX = 20.0


def cross_check(
    rim_centre: np.ndarray, area_centre: np.ndarray | None, radius_m: float, footprint_m: float
) -> tuple[np.ndarray, float]:
    """The centre to report and the factor (in [0, 1]) on the quality score.

    ``rim_centre``, ``area_centre``: the two estimates (camera frame, metres; None: the area fit
    did not pin one, the rim fit's stands alone); ``radius_m``: the rim's; ``footprint_m``: a
    pixel's size on the wall at the hole."""
    if area_centre is None:
        return rim_centre, 1.0
    apart_px = float(np.linalg.norm(area_centre - rim_centre)) / footprint_m
    trust = min(max(1.0 - (apart_px - _AGREE_PX) / (_DISAGREE_PX - _AGREE_PX), 0.0), 1.0)
    rim_px = radius_m / footprint_m
    if rim_px <= _AREA_RIM_PX:
        return area_centre, trust
    w_area = max(0.5, 1.0 - 0.5 * (rim_px - _AREA_RIM_PX) / (_MEAN_RIM_PX - _AREA_RIM_PX))
    return w_area * area_centre + (1.0 - w_area) * rim_centre, trust
