"""Two independent estimates of the hole's centre, and what their disagreement says (pure).

The rim fit (vision/rim_circle.py) takes the centre from the edge points along the rim; the area
fit (vision/hole_region.py) from the votes of the hundreds of pixels around it. Their errors come
from different things: the rim fit's run along whole arcs of the rim (a dropout beside the stereo
shadow, a ragged stretch of mixed pixels), the area fit's from the pixel grid quantising the
disc's edge, from how the shadow strip is modelled and, with nothing behind the hole, from how
few pixels vote "hole" at all (only the rim's mixed pixels do, and a dropout arc has none).

Each comes with a predicted standard error: the rim's rms·sqrt(2/n_eff)/fraction²
(detector._fit_circle), the area's from its fit's covariance (AreaFit.sigma_m). Each is taken as
a floor (_RIM_FLOOR_PX, _AREA_FLOOR_PX) plus a multiple of its own sigma (_RIM_SCALE,
_AREA_SCALE), in pixels, in quadrature: the floor is the error left where the pixels' noise
predicts almost none.

- The centre reported is the inverse-variance mean of the two with these sigmas: the better
  pinned one counts more, whichever it is. (Before: a weight by rim size alone, the area's
  centre alone up to 10 px; on small rims with nothing behind the area was the one 5-9 mm off
  while the rim fit was within 1 mm, and it was reported.)
- Its predicted standard error follows (sigma_m): the detector turns it into millimetres on the
  wall and doubts a centre not known to a fraction of the 5 mm a wrong find is; in pixels alone
  a 0.4 px centre is 0.3 mm at 0.3 m but 1.4 mm at 1.5 m. Two estimates further apart than
  their sigmas allow say that one of them is off by more than its sigma, and their mean lies
  between them, off by a share of that distance: the mean's sigma grows by the ratio (the
  Birge ratio, apart / combined sigma, when over 1). Each estimate's errors have a heavier
  tail than a Gaussian's (a rim fit 2.5 px off at a predicted 0.65 px: a whole arc of the
  rim), and this is where the pair shows it.
- A disagreement between the two beyond what their sigmas allow is doubt (trust): 1 up to
  _AGREE_SIGMAS combined sigmas apart, falling linearly to 0 at _DISAGREE_SIGMAS. In pixels
  alone (1.0 to 2.5 px before) a 4 px rim, whose centre is known to ~0.5 px, was doubted at
  agreement within its own accuracy, and a 40 px rim not doubted where it should be.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

# The sigmas' floors and scales (px), measured on the realistic synthetic D435 (docs/vision.md,
# seventh wave: 40 views a cell at 0.31-1.2 m, 10-50 mm holes, three things behind; each fit's
# error against its own predicted sigma, binned by that sigma). Before (0.5 px + 2x, 0.35 px +
# 1.5x) the centre reported was off by 0.84 of its sigma in median at 0.9-1.2 m (a 2-D Gaussian:
# 1.18), both fits' sigmas about twice their errors at range with a surface behind: small rims
# there were doubted for a sigma they did not have. Lower floors alone found more but made the
# tail heavier (confident finds up to 4.9 mm off at 0.9-1.2 m, 3.4 mm before): the errors of
# either fit have a heavier tail than a Gaussian's, which the Birge ratio below takes up.
# Measured again on the rim fit with the bore's prior (vision/rim_circle.py): the rim fit's
# error is now 0.2-0.4 of its sigma at 0.31-0.8 m (0.1-0.37 px at 0.13-0.47 px raw) but 0.7-0.9
# at 0.9-1.2 m from 0.45 px raw on, where its errors run along whole arcs; the area's 0.15-0.3 px
# at 0.12-0.24 px raw with a surface behind, two to three times its raw sigma with nothing behind
# at range. Of the values tried on the recorded candidates (rim floor 0.2-0.4, area floor
# 0.3-0.5 px, scales 1-3), these found the most at 0.9-1.2 m (1,176 of 1,440 views;
# 1,152 with 0.4 + 2x and 0.3 + 1.25x) with no more confident finds over 3 mm (5). A lower rim
# floor with a higher area floor (0.25 px + 2x, 0.42 px + 1x) weighs the rim fit more at 0.6 m
# (the median at 0.6 m with nothing behind 0.39 -> 0.37 mm) but doubts 1.2 m (found 1,115): the
# area's floor is 0.2-0.45 mm on the wall at every distance, 0.15 px at 0.9-1.2 m. The floors in
# quadrature keep a 1 px disagreement between two sharp estimates at 0.6 m within the
# agreement and 1.5 px beyond it (tests/vision/test_cross_check.py): 0.5-0.6 px.
_RIM_FLOOR_PX = 0.4
_RIM_SCALE = 2.25
_AREA_FLOOR_PX = 0.35
_AREA_SCALE = 1.0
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
    sigma_px *= max(apart, 1.0)  # the Birge ratio: apart further than the sigmas say
    trust = (_DISAGREE_SIGMAS - apart) / (_DISAGREE_SIGMAS - _AGREE_SIGMAS)
    return CrossCheck(centre, sigma_px * footprint_m, min(max(trust, 0.0), 1.0), 1.0 - w_area)
