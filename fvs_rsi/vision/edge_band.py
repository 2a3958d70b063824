"""Mixed-pixel rejection at depth edges: a 3x3 vote between wall and not-wall that ignores pixels
without depth.

Why. A stereo match straddling a depth edge gives "mixed" pixels in a band of a few pixels on both
sides of it: depths anywhere between the two surfaces or a little beyond, a different set every
frame. On the wall side of a hole's rim they look like "not wall" (deeper than the wall), inside
the hole some land within the wall's noise and look like wall. Either way they are a minority of
their neighbourhood as long as under half of the band is mixed, so a majority vote over the 3x3
neighbourhood puts the wall/not-wall boundary back where the rim is, unbiased for a straight edge
(for a rim of R px the vote moves it by well under a pixel, about 1/(3R) px). Pixels with no depth
(speckle, dropouts, the stereo shadow, nothing behind the hole) carry half a vote against the
wall: enough that mixed pixels beside them are not made wall, too little to erode the wall at a
speckle; and they become wall themselves only when surrounded by it (speckle), so a dropout arc
stays "unknown" instead of pushing the rim outwards.

A wall pixel can weigh double (``wall_votes=4``, DetectorParams.wall_votes): mixed pixels are
rarely wall-like on the hole side but nearly always not-wall on the wall side, and with the
symmetric vote half of the band mixed (plus a few dropouts) moves the rim outwards by 1-1.5 px
(radius 22.3 mm for 20 mm at 0.6 m); weighted, the radius median is 20.0-20.4 mm on those frames.
Without mixed pixels, though, the weighted vote makes the first pixels of a thick wall's bore
wall (seen obliquely), pulling the rim in: the detector's default stays symmetric, and the band's
outward bias is taken out after the vote, by fitting the rim from both sides of the band
(vision/rim_sides.py).
"""

from __future__ import annotations

import numpy as np

from fvs_rsi.vision.masks import box3_sum


def vote_wall(wall: np.ndarray, valid: np.ndarray, wall_votes: int = 2) -> np.ndarray:
    """Wall after the 3x3 vote. A pixel with depth is wall when its neighbourhood (itself
    included) votes so: +1 per wall pixel, −1 per not-wall pixel, −½ per pixel without depth
    (ties keep its own class). The half vote matters beside no depth (the stereo shadow inside a
    rim, nothing behind the hole): a mixed pixel there sees mostly wall among the neighbours
    that have depth, and would be made wall, fattening the wall into the hole. A pixel without
    depth becomes wall only when at least 6 of its 8 neighbours are wall (speckle inside the
    wall): beside a rim at most 3-5 are, and the rim stays.
    ``wall`` and ``valid``: boolean images of the same shape (``wall`` implies ``valid``).

    ``wall_votes``: what a wall pixel counts, in half votes (2: one vote, symmetric). Mixed
    pixels are not symmetric: their depths spread over the span between the surfaces (and
    beyond), so one on the hole side lands within the wall's noise band only now and then, while
    one on the wall side is off the wall nearly always. A wall-like pixel is then the stronger
    evidence; counted double (4) the rim's outward bias at half of the band mixed falls from
    about 1.5 px to under 0.5 px (see the module's docstring for the cost)."""
    # In half votes: +wall_votes wall, −2 not wall, −1 no depth (a pixel's code: wall + 2·valid;
    # a wall pixel without depth, which callers do not pass, counts wall_votes − 1 as before).
    code = wall.view(np.int8) + 2 * valid.view(np.int8)
    d = np.take(np.array([-1, wall_votes - 1, -2, wall_votes], dtype=np.int8), code)
    votes = box3_sum(d)
    walls = box3_sum(wall.view(np.int8))
    return np.where(valid, (votes > 0) | ((votes == 0) & wall), walls >= _SPECKLE_WALLS)


_SPECKLE_WALLS = 6
