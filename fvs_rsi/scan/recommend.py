"""The recommendation: the ranges of d, l, θ and φ in which the hole is reliably identified (pure).

The paper concludes from its scan "30 < d < 120 cm, −10 < θ < 10°, −10 < φ < 10°": one range per
parameter, such that the hole was found at every combination inside. That is what is computed
here: the largest box of the grid (a run of consecutive values on each axis) in which *every*
viewpoint reached the success rate ``min_success``. Largest = most viewpoints; between boxes of
the same size, the higher mean success rate, then the first found (a fixed order).

The box is found by enumeration with prefix sums: the two axes with the fewest value ranges are
looped over, the ranges of the other two are checked at once (numpy, in chunks). Every box is
looked at, so the result is exact; a 10·10·10·10 grid takes about a second.

The suggested ``[target]`` is the viewpoint at the middle of the box (lower middle on an even
count), as far from the box's edges as the grid allows.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fvs_rsi.scan.attempts import ViewpointResult
from fvs_rsi.scan.grid import AXES, Grid, Viewpoint

_CHUNK = 1 << 20  # box sums computed at once
_RATE_EPS = 1e-12  # 9/10 is 0.9 however it was computed


def reliable(result: ViewpointResult, min_success: float) -> bool:
    """The viewpoint reached the success rate a recommended one needs."""
    return result.attempts > 0 and result.success_rate >= min_success - _RATE_EPS


@dataclass(frozen=True, slots=True)
class Recommendation:
    ranges: dict[str, list[float]]  # axis name (AXES) -> [lo, hi]
    viewpoints: int  # inside the box
    mean_success: float
    target_viewpoint: Viewpoint


def recommend(
    grid: Grid, results: Sequence[ViewpointResult], min_success: float
) -> Recommendation | None:
    """None when no viewpoint reached ``min_success``. ``results`` in grid order."""
    if len(results) != int(np.prod(grid.shape)):
        raise ValueError(f"{len(results)} results for a grid of {int(np.prod(grid.shape))}")
    rates = np.array([r.success_rate for r in results], dtype=float).reshape(grid.shape)
    good = np.array([reliable(r, min_success) for r in results]).reshape(grid.shape)
    box = largest_good_box(good, rates)
    if box is None:
        return None
    lo, hi = box
    ranges = {
        name: [values[a], values[b]]
        for name, values, a, b in zip(AXES, grid.axes, lo, hi, strict=True)
    }
    inside = rates[tuple(slice(a, b + 1) for a, b in zip(lo, hi, strict=True))]
    middle = [values[(a + b) // 2] for values, a, b in zip(grid.axes, lo, hi, strict=True)]
    return Recommendation(ranges, int(inside.size), float(inside.mean()), Viewpoint(*middle))


def largest_good_box(
    good: np.ndarray, rates: np.ndarray
) -> tuple[tuple[int, ...], tuple[int, ...]] | None:
    """(lo, hi) index corners (inclusive) of the largest all-``good`` box of a 4-D array."""
    if not good.any():
        return None
    pairs = [_pairs(n) for n in good.shape]
    # Loop over the two axes with the fewest ranges; vectorise over the other two.
    order = sorted(range(4), key=lambda k: (len(pairs[k][0]), k))
    g = np.transpose(good, order)
    r = np.transpose(rates, order)
    (lo0, hi0), (lo1, hi1), (lo2, hi2), (lo3, hi3) = (pairs[k] for k in order)
    w3 = (hi3 - lo3 + 1)[None, :]
    best_key: tuple[int, float] | None = None
    best: tuple[int, ...] = ()
    # Chunks of axis-2 ranges keep the arrays at about _CHUNK elements however long the axes.
    chunk = max(1, _CHUNK // len(lo3))
    for (a0, b0), (a1, b1) in itertools.product(
        zip(lo0, hi0, strict=True), zip(lo1, hi1, strict=True)
    ):
        block_good = np.asarray(g[a0 : b0 + 1, a1 : b1 + 1].all(axis=(0, 1)))
        if not block_good.any():
            continue
        bad_prefix = _prefix(~block_good)
        rate_prefix = _prefix(r[a0 : b0 + 1, a1 : b1 + 1].sum(axis=(0, 1)))
        outer = (b0 - a0 + 1) * (b1 - a1 + 1)
        for start in range(0, len(lo2), chunk):
            part = slice(start, start + chunk)
            c_lo2, c_hi2 = lo2[part], hi2[part]
            bad = _box_sums(bad_prefix, c_lo2, c_hi2, lo3, hi3)
            size = np.where(bad == 0, outer * (c_hi2 - c_lo2 + 1)[:, None] * w3, 0)
            top = int(size.max())
            if top == 0 or (best_key is not None and top < best_key[0]):
                continue
            # Among the largest boxes here: the best mean rate (the first one on a tie).
            rate_sum = _box_sums(rate_prefix, c_lo2, c_hi2, lo3, hi3)
            candidates = np.flatnonzero(size.ravel() == top)
            pick = candidates[int(np.argmax(rate_sum.ravel()[candidates]))]
            i2, i3 = np.unravel_index(pick, size.shape)
            key = (top, round(float(rate_sum[i2, i3]) / top, 9))
            if best_key is None or key > best_key:
                best_key = key
                best = (a0, b0, a1, b1, int(c_lo2[i2]), int(c_hi2[i2]), int(lo3[i3]), int(hi3[i3]))
    if best_key is None:
        return None
    lo_t, hi_t = best[0::2], best[1::2]
    lo = [0] * 4
    hi = [0] * 4
    for pos, axis in enumerate(order):
        lo[axis], hi[axis] = lo_t[pos], hi_t[pos]
    return tuple(lo), tuple(hi)


def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Every index range lo <= hi on an axis of n values."""
    lo, hi = np.triu_indices(n)
    return lo, hi


def _prefix(values: np.ndarray) -> np.ndarray:
    """2-D prefix sums with a zero first row and column."""
    out = np.zeros((values.shape[0] + 1, values.shape[1] + 1))
    out[1:, 1:] = np.cumsum(np.cumsum(values, axis=0), axis=1)
    return out


def _box_sums(
    prefix: np.ndarray, lo2: np.ndarray, hi2: np.ndarray, lo3: np.ndarray, hi3: np.ndarray
) -> np.ndarray:
    """Sums over every box [lo2..hi2] x [lo3..hi3], as a (ranges2, ranges3) array."""
    a, b = lo2[:, None], hi2[:, None] + 1
    c, d = lo3[None, :], hi3[None, :] + 1
    return prefix[b, d] - prefix[a, d] - prefix[b, c] + prefix[a, c]
