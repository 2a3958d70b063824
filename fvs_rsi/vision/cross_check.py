"""Two independent estimates of the hole's centre, and what their disagreement says (pure).

The rim fit (vision/rim_circle.py) takes the centre from the edge points along the rim; the area
fit (vision/hole_region.py) from the votes of the hundreds of pixels around it. Their errors come
from different things: the rim fit's run along whole arcs of the rim (a dropout beside the stereo
shadow, a ragged stretch of mixed pixels), the area fit's from the pixel grid quantising the
disc's edge, from how the shadow strip is modelled and, with nothing behind the hole, from how
few pixels vote "hole" at all (only the rim's mixed pixels do, and a dropout arc has none).

Each comes with a predicted standard error: the rim's rms·sqrt(2/n)/fraction² (detector._score),
the area's from its fit's covariance (AreaFit.sigma_m). Both are too small as they stand: they
are what the pixels' noise explains, and the errors that matter are systematic (whole arcs of
the rim, a grid of pixels). Measured on bench_vision --full (seeds 1 and 2, 17,000 candidates),
the area's centre was off by about 3 of its sigmas in median and the rim's by 5; so each is
taken as a floor (_RIM_FLOOR_PX, _AREA_FLOOR_PX) plus a multiple of its own sigma
(_RIM_SCALE, _AREA_SCALE), in pixels, in quadrature.

- The centre reported is the inverse-variance mean of the two with these sigmas: the better
  pinned one counts more, whichever it is. (Before: a weight by rim size alone, the area's
  centre alone up to 10 px; on small rims with nothing behind the area was the one 5-9 mm off
  while the rim fit was within 1 mm, and it was reported.)
- Its predicted standard error follows (sigma_m): the detector turns it into millimetres on the
  wall and doubts a centre not known to a fraction of the 5 mm a wrong find is; in pixels alone
  a 0.4 px centre is 0.3 mm at 0.3 m but 1.4 mm at 1.5 m.
- A disagreement between the two beyond what their sigmas allow is doubt (trust): 1 up to
  _AGREE_SIGMAS combined sigmas apart, falling linearly to 0 at _DISAGREE_SIGMAS. In pixels
  alone (1.0 to 2.5 px before) a 4 px rim, whose centre is known to ~0.5 px, was doubted at
  agreement within its own accuracy, and a 40 px rim not doubted where it should be.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

# The sigmas' floors and scales (px). The floor is the error left where the pixels' noise
# predicts almost none (the pixel grid, mixed pixels): on bench_vision --full the median error
# was 0.35-0.4 px at the smallest predicted sigmas, for either fit. The values: of those tried
# (floors 0.3-0.6, scales 1.5-3, the /tmp diagnostics re-deciding the recorded candidates of
# --full, seeds 1 and 2), the ones that left no wrong find and found the most; the area's floor
# the lower of the two, as the area's centre does not rest on one arc of the rim (1.0 m, 0.19 m
# off-axis: tests/vision/test_detector.py::test_far_range_realistic_never_confidently_wrong).
_RIM_FLOOR_PX = 0.5
_AREA_FLOOR_PX = 0.35
_AREA_SCALE = 1.5
_RIM_SCALE = 2.0
# Agreement, in combined sigmas (hypot of the two): 2 agree (a 5 % chance to be further apart by
# noise alone), 4 and beyond is a contradiction, one of the two is off.
_AGREE_SIGMAS = 2.0
_DISAGREE_SIGMAS = 4.0


class CrossCheck(NamedTuple):
    centre: np.ndarray  # camera frame, metres
    sigma_m: float  # its predicted standard error on the wall (metres)
    trust: float  # in [0, 1]: 1 when the estimates agree within their sigmas
    rim_weight: float  # in [0, 1]: the rim fit's share of the centre (1: the rim fit's alone)


def cross_check(
    rim_centre: np.ndarray,
    rim_sigma_px: float,
    area_centre: np.ndarray | None,
    area_sigma_px: float,
    footprint_m: float,
) -> CrossCheck:
    """The centre to report, its standard error and the trust the two estimates' agreement gives.

    ``rim_centre``, ``area_centre``: the two estimates (camera frame, metres; None: the area fit
    did not pin one, the rim fit's stands alone); ``rim_sigma_px``, ``area_sigma_px``: their
    predicted standard errors as the fits give them (pixels on the wall); ``footprint_m``: a
    pixel's size on the wall at the hole."""
    s_rim = math.hypot(_RIM_FLOOR_PX, _RIM_SCALE * rim_sigma_px)
    if area_centre is None or not math.isfinite(area_sigma_px):
        return CrossCheck(rim_centre, s_rim * footprint_m, 1.0, 1.0)
    s_area = math.hypot(_AREA_FLOOR_PX, _AREA_SCALE * area_sigma_px)
    w_area = s_rim * s_rim / (s_area * s_area + s_rim * s_rim)
    centre = w_area * area_centre + (1.0 - w_area) * rim_centre
    sigma_px = math.hypot(w_area * s_area, (1.0 - w_area) * s_rim)
    apart_px = float(np.linalg.norm(area_centre - rim_centre)) / footprint_m
    apart = apart_px / math.hypot(s_area, s_rim)  # in combined sigmas
    trust = (_DISAGREE_SIGMAS - apart) / (_DISAGREE_SIGMAS - _AGREE_SIGMAS)
    return CrossCheck(centre, sigma_px * footprint_m, min(max(trust, 0.0), 1.0), 1.0 - w_area)
