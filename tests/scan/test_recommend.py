"""fvs_rsi.scan.recommend: the largest all-good box, checked against brute force."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi.scan.attempts import ViewpointResult
from fvs_rsi.scan.grid import Grid, Viewpoint
from fvs_rsi.scan.recommend import largest_good_box, recommend, reliable


def brute_force(good: np.ndarray, rates: np.ndarray) -> tuple[int, float] | None:
    """(size, mean rate) of the best box, by trying every box."""
    best = None
    ranges = [[(a, b) for a in range(n) for b in range(a, n)] for n in good.shape]
    for box in itertools.product(*ranges):
        sl = tuple(slice(a, b + 1) for a, b in box)
        if good[sl].all():
            key = (good[sl].size, round(float(rates[sl].mean()), 9))
            best = key if best is None or key > best else best
    return best


@settings(max_examples=80, deadline=None)
@given(
    shape=st.tuples(*(st.integers(1, 4),) * 4),
    seed=st.integers(0, 2**32 - 1),
    threshold=st.floats(0.0, 0.9),
)
def test_box_is_the_largest_and_best(shape: tuple, seed: int, threshold: float) -> None:
    rates = np.random.default_rng(seed).random(shape)
    good = rates > threshold
    box = largest_good_box(good, rates)
    expected = brute_force(good, rates)
    if expected is None:
        assert box is None
        return
    lo, hi = box
    sl = tuple(slice(a, b + 1) for a, b in zip(lo, hi, strict=True))
    assert good[sl].all()
    assert (good[sl].size, round(float(rates[sl].mean()), 9)) == expected


def test_chunked_search_finds_the_same_box(monkeypatch: pytest.MonkeyPatch) -> None:
    import fvs_rsi.scan.recommend as module

    rates = np.random.default_rng(7).random((1, 2, 11, 12))
    good = rates > 0.15
    whole = largest_good_box(good, rates)
    monkeypatch.setattr(module, "_CHUNK", 50)  # a few axis-2 ranges at a time
    assert largest_good_box(good, rates) == whole
    lo, hi = whole
    sl = tuple(slice(a, b + 1) for a, b in zip(lo, hi, strict=True))
    assert (good[sl].size, round(float(rates[sl].mean()), 9)) == brute_force(good, rates)


def results_for(grid: Grid, rates: np.ndarray, attempts: int = 10) -> list[ViewpointResult]:
    out = []
    for vp, rate in zip(grid.viewpoints(), rates.ravel(), strict=True):
        found = round(rate * attempts)
        out.append(ViewpointResult(vp, attempts, found, 1.0, None, None, None, None, None))
    return out


def test_recommendation_is_the_ranges_of_the_box_and_its_middle() -> None:
    grid = Grid((0.3, 0.6, 0.9, 1.2), (0.0, 0.15, 0.3, 0.45), (-10.0, 0.0, 10.0), (-10, 0, 10))
    rates = np.ones(grid.shape)
    rates[0] = 0.0  # nothing at 0.3 m
    rates[:, 3, 2, :] = 0.5  # the hole leaves the image at l = 0.45 with θ = 10°
    rates[2, 1, 1, 1] = 0.9  # exactly the threshold counts
    rec = recommend(grid, results_for(grid, rates), 0.9)
    assert rec.ranges == {
        "d_m": [0.6, 1.2],
        "l_m": [0.0, 0.3],
        "theta_deg": [-10.0, 10.0],
        "phi_deg": [-10, 10],
    }
    assert rec.viewpoints == 3 * 3 * 3 * 3
    assert rec.mean_success == pytest.approx((81 - 0.1) / 81)
    assert rec.target_viewpoint == Viewpoint(0.9, 0.15, 0.0, 0)


def test_no_recommendation_when_nothing_is_reliable() -> None:
    grid = Grid((0.6, 0.9), (0.0,), (0.0,), (0.0,))
    assert recommend(grid, results_for(grid, np.array([0.8, 0.0])), 0.9) is None
    with pytest.raises(ValueError, match="2 results for a grid of 3"):
        recommend(Grid((0.6, 0.9, 1.2), (0.0,), (0.0,), (0.0,)), results_for(grid, np.ones(2)), 0.9)


def test_reliable_needs_attempts() -> None:
    vp = Viewpoint(0.6, 0, 0, 0)
    assert reliable(ViewpointResult(vp, 10, 9, None, None, None, None, None, None), 0.9)
    assert not reliable(ViewpointResult(vp, 0, 0, None, None, None, None, None, None), 0.9)
