import numpy as np
import pytest

from fvs_rsi.vision.cross_check import cross_check

RIM = np.array([0.01, -0.02, 0.6])
FOOTPRINT_M = 0.6 / 424.0  # a pixel on a wall 0.6 m away (D435 at 848x480)


def _apart(px: float) -> np.ndarray:
    return RIM + np.array([0.6, 0.8, 0.0]) * px * FOOTPRINT_M


def test_a_small_rim_takes_the_area_centre_and_doubts_it_as_much():
    small, large = 5.0 * FOOTPRINT_M, 20.0 * FOOTPRINT_M
    area = _apart(0.8)
    assert cross_check(RIM, area, small, FOOTPRINT_M) == (area, 1.0)
    # Far apart, the area can be the one far off (nothing behind a small hole at range).
    area = _apart(2.0)
    centre, trust = cross_check(RIM, area, small, FOOTPRINT_M)
    assert centre is area and trust < 0.5
    assert trust == cross_check(RIM, area, large, FOOTPRINT_M)[1]


@pytest.mark.parametrize("apart_px", [0.0, 0.5, 0.95])
def test_a_large_rim_whose_estimates_agree_keeps_its_centre_at_full_trust(apart_px):
    centre, trust = cross_check(RIM, _apart(apart_px), 20.0 * FOOTPRINT_M, FOOTPRINT_M)
    assert centre is RIM and trust == 1.0


def test_disagreement_on_a_large_rim_is_doubt_not_a_swap():
    radius = 20.0 * FOOTPRINT_M
    trusts = [cross_check(RIM, _apart(px), radius, FOOTPRINT_M)[1] for px in (1.2, 1.75, 2.3)]
    assert trusts == sorted(trusts, reverse=True) and trusts[0] < 1.0
    assert trusts[0] > 0.5 > trusts[2]  # beyond 1.75 px apart: under the service's min_quality
    centre, trust = cross_check(RIM, _apart(3.0), radius, FOOTPRINT_M)
    assert centre is RIM and trust == 0.0


def test_no_area_estimate_leaves_the_rim_fit_alone():
    assert cross_check(RIM, None, 5.0 * FOOTPRINT_M, FOOTPRINT_M) == (RIM, 1.0)
