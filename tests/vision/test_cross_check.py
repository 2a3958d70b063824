import math

import numpy as np
import pytest

from fvs_rsi.vision.cross_check import cross_check

RIM = np.array([0.01, -0.02, 0.6])
FOOTPRINT_M = 0.6 / 424.0  # a pixel on a wall 0.6 m away (D435 at 848x480)
SHARP, LOOSE = 0.05, 0.4  # predicted sigmas (px) of a well and of a poorly pinned estimate


def _apart(px: float) -> np.ndarray:
    return RIM + np.array([0.6, 0.8, 0.0]) * px * FOOTPRINT_M


def test_estimates_that_agree_give_a_mean_better_known_than_either_at_full_trust():
    area = _apart(0.5)
    check = cross_check(RIM, SHARP, area, SHARP, FOOTPRINT_M)
    along = area - RIM
    t = float((check.centre - RIM) @ along / (along @ along))
    assert 0.2 < t < 0.8 and np.allclose(check.centre, RIM + t * along)
    assert check.trust == 1.0
    alone = cross_check(RIM, SHARP, None, math.inf, FOOTPRINT_M)
    assert check.sigma_m < alone.sigma_m


def test_the_better_pinned_estimate_weighs_more_whichever_it_is():
    area = _apart(0.8)
    to_area = [
        np.linalg.norm(cross_check(RIM, rim_s, area, area_s, FOOTPRINT_M).centre - area)
        for rim_s, area_s in ((LOOSE, SHARP), (SHARP, SHARP), (SHARP, LOOSE))
    ]
    assert to_area == sorted(to_area) and to_area[0] < 0.5 * to_area[1] < to_area[2]
    # A small rim with nothing behind: the area's few votes leave it loose; the rim fit's
    # centre is not thrown away for it (it was, up to 10 px of radius, before): it counts more.
    assert to_area[2] > 0.5 * np.linalg.norm(area - RIM)


def test_disagreement_beyond_the_sigmas_is_doubt():
    trusts = [cross_check(RIM, SHARP, _apart(px), SHARP, FOOTPRINT_M).trust for px in (1, 2, 3)]
    assert trusts[0] == 1.0 and trusts == sorted(trusts, reverse=True) and trusts[2] == 0.0
    assert 0.0 < trusts[1] < 1.0
    # The same distance between two loose estimates is no contradiction: a 4 px rim's centre
    # is known to about half a pixel, not a tenth.
    assert cross_check(RIM, LOOSE, _apart(2.0), LOOSE, FOOTPRINT_M).trust == 1.0
    # In pixels on the wall: the same distance twice as far away is half the doubt.
    near = cross_check(RIM, SHARP, _apart(2.0), SHARP, FOOTPRINT_M).trust
    assert cross_check(RIM, SHARP, _apart(2.0), SHARP, 2.0 * FOOTPRINT_M).trust > near


def test_no_area_estimate_leaves_the_rim_fit_alone():
    check = cross_check(RIM, SHARP, None, math.inf, FOOTPRINT_M)
    assert check.centre is RIM and check.trust == 1.0
    assert check.sigma_m > SHARP * FOOTPRINT_M  # the floor: the error the noise does not explain
    assert cross_check(RIM, LOOSE, None, math.inf, FOOTPRINT_M).sigma_m > check.sigma_m


def test_the_sigma_is_on_the_wall_in_metres():
    # The same pixels twice as far away: a centre known half as well in millimetres.
    near = cross_check(RIM, SHARP, _apart(0.3), LOOSE, FOOTPRINT_M).sigma_m
    far = cross_check(RIM, SHARP, _apart(0.3), LOOSE, 2.0 * FOOTPRINT_M).sigma_m
    assert far == pytest.approx(2.0 * near)


def test_the_rim_weight_is_the_rim_fit_s_share_of_the_centre():
    # The detector doubts the centre for the rim fit's ragged rim only by this share of it.
    area = _apart(1.0)
    for rim_s, area_s in ((LOOSE, SHARP), (SHARP, SHARP), (SHARP, LOOSE)):
        check = cross_check(RIM, rim_s, area, area_s, FOOTPRINT_M)
        expected = check.rim_weight * RIM + (1.0 - check.rim_weight) * area
        assert np.allclose(check.centre, expected, rtol=0.0, atol=1e-12)
    assert cross_check(RIM, LOOSE, area, SHARP, FOOTPRINT_M).rim_weight < 0.5
    assert cross_check(RIM, SHARP, area, LOOSE, FOOTPRINT_M).rim_weight > 0.5
    assert cross_check(RIM, LOOSE, None, math.inf, FOOTPRINT_M).rim_weight == 1.0


def test_estimates_further_apart_than_their_sigmas_allow_widen_the_sigma():
    # One of two estimates 3 combined sigmas apart is off by more than its sigma, and their mean
    # lies between them: its sigma grows with the distance (the Birge ratio), where the two
    # sigmas alone would promise the same as for two that agree. Within them it does not.
    sigma = [cross_check(RIM, SHARP, _apart(px), SHARP, FOOTPRINT_M).sigma_m for px in (0.1, 0.2)]
    assert sigma[0] == sigma[1]
    far = [cross_check(RIM, SHARP, _apart(px), SHARP, FOOTPRINT_M).sigma_m for px in (1.5, 3.0)]
    assert far[0] > 2.5 * sigma[0]
    assert far[1] == pytest.approx(2.0 * far[0])
