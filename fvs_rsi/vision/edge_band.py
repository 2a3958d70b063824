"""Mixed-pixel rejection at depth edges: a 3x3 vote between wall and not-wall that ignores pixels
without depth.

Why. A stereo match straddling a depth edge gives "mixed" pixels in a band of a few pixels on both
sides of it: depths anywhere between the two surfaces or a little beyond, a different set every
frame. On the wall side of a hole's rim they look like "not wall" (deeper than the wall), inside
the hole some land within the wall's noise and look like wall. Either way they are a minority of
their neighbourhood as long as under half of the band is mixed, so a majority vote over the 3x3
neighbourhood puts the wall/not-wall boundary back where the rim is, unbiased for a straight edge
(for a rim of R px the vote moves it by well under a pixel, about 1/(3R) px). Pixels with no depth
(speckle, dropouts, the stereo shadow, nothing behind the hole) carry no vote: they neither make a
wall nor take one away, so isolated speckle in the wall disappears and a dropout arc stays
"unknown" instead of pushing the rim outwards.
"""

from __future__ import annotations

import numpy as np


def vote_wall(wall: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Wall after the 3x3 vote. A pixel with depth is wall when more of its valid neighbours
    (itself included) are wall than not (ties keep its own class). A pixel without depth becomes
    wall only when at least 6 of its 8 neighbours are wall (speckle inside the wall): beside a
    rim, where no depth is the hole's inside or its shadow, at most 3-5 are, and the rim stays.
    ``wall`` and ``valid``: boolean images of the same shape (``wall`` implies ``valid``)."""
    # +1 per wall vote, -1 per not-wall vote, 0 for no depth; the 3x3 sum decides.
    d = wall.astype(np.int8) - (valid & ~wall).astype(np.int8)
    votes = _box3(d)
    walls = _box3(wall.astype(np.int8))
    return np.where(valid, (votes > 0) | ((votes == 0) & wall), walls >= _SPECKLE_WALLS)


_SPECKLE_WALLS = 6


def _box3(a: np.ndarray) -> np.ndarray:
    """3x3 sums (edge pixels repeated beyond the border)."""
    p = np.pad(a, 1, mode="edge")
    rows = p[:-2] + p[1:-1] + p[2:]
    return rows[:, :-2] + rows[:, 1:-1] + rows[:, 2:]
