"""Fast exact image primitives for the detector's masks (pure, numpy + scipy.ndimage).

Why a module of its own: the detector runs these on every frame and every candidate, on images
of a few thousand to a hundred thousand pixels, where numpy's per-call overhead and scipy's
general-purpose iterations dominate. Each function here gives *exactly* the result of the
straightforward formulation it replaces (integer sums, boolean sets), only with fewer passes
over the image:

- box3_sum: 3x3 sums with the edge pixels repeated beyond the border (np.pad(mode="edge") and
  nine adds), padded into one preallocated array;
- fill_holes: scipy.ndimage.binary_fill_holes (background not 4-connected to the image border
  becomes foreground) by one labelling pass instead of an iterated dilation;
- label4: scipy.ndimage.label with its default (4-connected) structure built once, not per call;
- dilate_square: ndimage.maximum_filter(size=2·reach+1) of a boolean mask, as shifted ORs (its
  default border mode, reflect, only repeats values already in the window: the window is simply
  cut at the border, which the zero padding here gives).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def box3_sum(a: np.ndarray) -> np.ndarray:
    """3x3 sums of a 2-D integer array, edge pixels repeated beyond the border (the dtype of
    ``a``: the caller keeps the sums within it)."""
    h, w = a.shape
    p = np.empty((h + 2, w + 2), dtype=a.dtype)
    p[1:-1, 1:-1] = a
    p[0, 1:-1] = a[0]
    p[-1, 1:-1] = a[-1]
    p[:, 0] = p[:, 1]
    p[:, -1] = p[:, -2]
    rows = p[:-2] + p[1:-1]
    rows += p[2:]
    out = rows[:, :-2] + rows[:, 1:-1]
    out += rows[:, 2:]
    return out


# scipy.ndimage.label's default structure in 2-D (generate_binary_structure(2, 1)): 4-neighbours.
_CROSS = np.array([[False, True, False], [True, True, True], [False, True, False]])


def label4(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """4-connected regions of a 2-D mask: (labels 1..count, 0 outside), as ndimage.label."""
    labels, count = ndimage.label(mask, structure=_CROSS)
    return labels, int(count)


def fill_holes(mask: np.ndarray) -> np.ndarray:
    """``mask`` with every background region that does not reach the image border (4-connected)
    filled: what scipy.ndimage.binary_fill_holes gives, in one labelling pass."""
    labels, count = label4(~mask)
    if count == 0:
        return mask.copy()
    outside = np.zeros(count + 1, dtype=bool)
    for edge in (labels[0], labels[-1], labels[:, 0], labels[:, -1]):
        outside[edge] = True
    outside[0] = False
    return ~outside[labels]


def dilate_square(mask: np.ndarray, reach: int) -> np.ndarray:
    """Pixels within ``reach`` pixels (a square, Chebyshev distance) of a pixel of ``mask``."""
    h, w = mask.shape
    n = 2 * reach + 1
    p = np.zeros((h + 2 * reach, w), dtype=bool)
    p[reach : reach + h] = mask
    rows = p[0:h].copy()
    for k in range(1, n):
        rows |= p[k : k + h]
    p = np.zeros((h, w + 2 * reach), dtype=bool)
    p[:, reach : reach + w] = rows
    out = p[:, 0:w].copy()
    for k in range(1, n):
        out |= p[:, k : k + w]
    return out
