"""fvs_rsi.scan.attempts: what counts as a success, and a viewpoint's figures."""

import math

import numpy as np
import pytest

from fvs_rsi.pose import pose_to_matrix
from fvs_rsi.scan.attempts import judge_attempt, summarise
from fvs_rsi.scan.grid import Viewpoint

TRUTH = pose_to_matrix(0.0, 0.15, 0.6, 0.0, 0.0, 0.0)
VP = Viewpoint(0.6, 0.0, 0.0, 0.0)


def test_a_success_is_a_hole_the_service_would_use() -> None:
    assert judge_attempt(True, 0.8, TRUTH, 0.5).success
    low = judge_attempt(True, 0.4, TRUTH, 0.5)
    assert not low.success and low.detected and low.quality == 0.4
    none = judge_attempt(False, 0.0, None, 0.5)
    assert not none.success and not none.detected and none.quality == 0.0
    broken = np.full((4, 4), math.nan)
    assert not judge_attempt(True, 0.9, broken, 0.5).detected
    assert not judge_attempt(True, math.nan, TRUTH, 0.5).success


def test_errors_against_the_truth() -> None:
    measured = pose_to_matrix(0.003, 0.15, 0.604, 0.0, 2.0, 0.0)
    a = judge_attempt(True, 0.9, measured, 0.5, truth=TRUTH, in_view=True)
    assert a.position_error_m == pytest.approx(0.005)
    assert a.axis_error_deg == pytest.approx(2.0)
    assert a.in_view is True
    b = judge_attempt(True, 0.9, measured, 0.5)  # no truth: no errors
    assert b.position_error_m is None and b.axis_error_deg is None and b.in_view is None


def test_summary_of_a_viewpoint() -> None:
    off = pose_to_matrix(0.002, 0.15, 0.6, 0.0, 0.0, 0.0)
    attempts = [
        judge_attempt(True, 1.0, TRUTH, 0.5, TRUTH, True),
        judge_attempt(True, 0.8, off, 0.5, TRUTH, True),
        judge_attempt(True, 0.2, off, 0.5, TRUTH, True),  # detected, not used
        judge_attempt(False, 0.0, None, 0.5, TRUTH, False),
    ]
    r = summarise(VP, attempts)
    assert (r.attempts, r.found, r.success_rate) == (4, 2, 0.5)
    assert r.mean_quality == pytest.approx((1.0 + 0.8 + 0.2) / 3)
    assert r.position_error_mm == pytest.approx(1.0)  # over the two successes
    assert r.position_error_max_mm == pytest.approx(2.0)
    assert r.axis_error_deg == pytest.approx(0.0, abs=1e-9)
    assert r.in_view == 0.75


def test_summary_with_nothing_found_or_no_attempts() -> None:
    r = summarise(VP, [judge_attempt(False, 0.0, None, 0.5)] * 3)
    assert (r.found, r.success_rate, r.mean_quality, r.position_error_mm) == (0, 0.0, None, None)
    assert summarise(VP, []).success_rate == 0.0
