import numpy as np
import pytest

from fvs_rsi.vision.cross_check import cross_check

RIM = np.array([0.01, -0.02, 0.6])
FOOTPRINT_M = 0.6 / 424.0  # a pixel on a wall 0.6 m away (D435 at 848x480)
LARGE, SMALL = 20.0 * FOOTPRINT_M, 5.0 * FOOTPRINT_M  # rim radii


def _apart(px: float) -> np.ndarray:
    return RIM + np.array([0.6, 0.8, 0.0]) * px * FOOTPRINT_M


@pytest.mark.parametrize("apart_px", [0.0, 0.5, 0.95])
def test_estimates_that_agree_give_their_mean_at_full_trust(apart_px):
    area = _apart(apart_px)
    centre, trust = cross_check(RIM, area, LARGE, FOOTPRINT_M)
    assert np.allclose(centre, 0.5 * (RIM + area)) and trust == 1.0


def test_disagreement_is_doubt():
    trusts = [cross_check(RIM, _apart(px), LARGE, FOOTPRINT_M)[1] for px in (1.2, 1.75, 2.3)]
    assert trusts == sorted(trusts, reverse=True) and trusts[0] < 1.0
    assert trusts[0] > 0.5 > trusts[2]  # beyond 1.75 px apart: under the service's min_quality
    assert cross_check(RIM, _apart(3.0), LARGE, FOOTPRINT_M)[1] == 0.0
    # In pixels on the wall: the same distance twice as far away is half the doubt.
    assert cross_check(RIM, _apart(1.9), LARGE, 2.0 * FOOTPRINT_M)[1] == 1.0


def test_no_area_estimate_leaves_the_rim_fit_alone():
    centre, trust = cross_check(RIM, None, LARGE, FOOTPRINT_M)
    assert centre is RIM and trust == 1.0


def test_a_small_rim_reports_the_area_centre_with_the_same_doubt():
    area = _apart(2.0)
    centre, trust = cross_check(RIM, area, SMALL, FOOTPRINT_M)
    assert centre is area and trust == cross_check(RIM, area, LARGE, FOOTPRINT_M)[1] < 0.5


def test_the_area_weighs_more_on_smaller_rims():
    area = _apart(0.8)
    errs = [
        np.linalg.norm(cross_check(RIM, area, r_px * FOOTPRINT_M, FOOTPRINT_M)[0] - area)
        for r_px in (9.0, 12.0, 15.0, 18.0, 20.0, 40.0)
    ]
    assert errs[0] == 0.0 and errs == sorted(errs)
    assert errs[-2] == pytest.approx(0.5 * np.linalg.norm(area - RIM)) == errs[-1]
