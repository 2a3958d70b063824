"""The rim seen from both sides: edge points of the wall and of the hole's interior (pure, numpy).

Why. Mixed pixels lie in a band on *both* sides of a depth edge, and their depths are rarely
like the wall's or like the interior's. So the wall's boundary (wall pixels against the rest)
runs through the mixed pixels on the wall side and lies *outside* the rim, and the interior's
boundary (pixels like the surface behind, or no depth when nothing is behind) runs through the
mixed pixels on the hole side and lies *inside* it, by about the same amount: the band and its
share of mixed pixels are the same on both sides. A rim fitted to both sets, each with its own
offset ±δ (vision/rim_circle.py), has the rim between them whatever the share: the fit no longer
depends on how many mixed pixels a vote leaves.

Edge points come in three kinds (``side``):
- 0: wall against interior directly (no mixed pixel between: the rim itself), or wall against
  no depth (*unseen*: a dropout or the stereo shadow, the rim only bounded from outside);
- +1: wall against a mixed pixel (the wall's boundary, outside the rim by δ on average);
- −1: interior against a mixed pixel (the interior's boundary, inside the rim by δ).
"""

from __future__ import annotations

import numpy as np

from fvs_rsi.vision.masks import dilate_square, fill_holes, label4

# An interior pixel with depth agrees (within the wall's tolerance, in inverse depth) with at
# least this many of its 8 neighbours: the surface behind, or a bore, is smooth; a mixed pixel's
# depth is drawn anew for each pixel and agrees with a neighbour only by chance.
_MIN_AGREEING = 3
_MIXED_REACH_PX = 3  # the widest band of mixed pixels on either side of the rim


def interior(region: np.ndarray, w: np.ndarray, tol2: np.ndarray) -> np.ndarray:
    """The hole's interior inside ``region`` (the hole's pixels, wall excluded): no depth, or
    depth that agrees with its neighbours (a surface), as one filled blob (mixed pixels
    enclosed by it are interior too). ``w``: inverse depth (0 = none), ``tol2``: the squared
    tolerance in w per pixel."""
    h, wd = w.shape
    # Padded by a pixel without depth (it agrees with nothing), so each neighbour is one view.
    padded = np.zeros((h + 2, wd + 2), dtype=w.dtype)
    padded[1:-1, 1:-1] = w
    has_padded = padded > 0.0
    has = has_padded[1:-1, 1:-1]
    agree = np.zeros(w.shape, dtype=np.int8)
    d = np.empty_like(w)
    agrees = np.empty(w.shape, dtype=bool)
    for dv in (0, 1, 2):
        for du in (0, 1, 2):
            if dv == 1 and du == 1:
                continue
            np.subtract(w, padded[dv : dv + h, du : du + wd], out=d)
            np.multiply(d, d, out=d)
            np.less(d, tol2, out=agrees)
            agrees &= has_padded[dv : dv + h, du : du + wd]
            agree += agrees
    core = region & has & (agree >= _MIN_AGREEING)
    labels, count = label4(core)
    if count == 0:
        return core
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    sizes[0] = 0
    return fill_holes(labels == int(np.argmax(sizes)))


def rim_edges(
    region: np.ndarray, inner: np.ndarray, has_depth: np.ndarray, off_wall: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Edge points (u, v) of the rim, whether each is unseen, and its side (see the module).

    ``region``: the hole (everything not wall, filled); ``inner``: its interior (interior());
    ``has_depth``: pixels with depth; ``off_wall``: pixels with depth off the wall by more than
    its full tolerance (a depth edge seen)."""
    mixed = region & has_depth & ~inner
    # The band the rim's mixed pixels lie in: within a few pixels of the wall. Mixed pixels
    # farther in are those of an edge inside the hole (the stereo shadow on the surface behind).
    near_wall = dilate_square(~region, _MIXED_REACH_PX)
    wall_u, wall_v, hole_px, _ = _pairs(region)
    unseen = ~off_wall[hole_px]
    side_wall = np.where(mixed[hole_px], 1, 0).astype(np.int8)
    in_u, in_v, _, out_px = _pairs(inner)
    # The interior against a mixed pixel of the rim's band (against wall: already a wall edge).
    keep = mixed[out_px] & near_wall[out_px]
    u = np.concatenate((wall_u, in_u[keep]))
    v = np.concatenate((wall_v, in_v[keep]))
    # Seen only where the mixed pixel is off the wall: the ragged outline of a blob of no depth
    # in the wall (no hole) leaves wall pixels inside it, and they are no depth edge.
    in_unseen = ~off_wall[out_px[0][keep], out_px[1][keep]]
    return (
        u,
        v,
        np.concatenate((unseen, in_unseen)),
        np.concatenate((side_wall, np.full(int(np.count_nonzero(keep)), -1, dtype=np.int8))),
    )


def _pairs(
    inside: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Midpoints (u, v) between the pixels of ``inside`` and their 4-neighbours outside it, and
    the (rows, cols) of the inside and the outside pixel of each pair."""
    us, vs, ins_v, ins_u, out_v, out_u = [], [], [], [], [], []
    for axis in (1, 0):
        a = [slice(None), slice(None)]
        b = [slice(None), slice(None)]
        a[axis], b[axis] = slice(None, -1), slice(1, None)
        cross = inside[tuple(a)] != inside[tuple(b)]
        v, u = np.nonzero(cross)
        first_in = inside[tuple(a)][v, u]
        step_in = (~first_in).astype(np.intp)  # the inside pixel is the next one along the axis
        step_out = first_in.astype(np.intp)
        if axis == 1:
            ins_v.append(v)
            ins_u.append(u + step_in)
            out_v.append(v)
            out_u.append(u + step_out)
            us.append(u + 0.5)
            vs.append(v.astype(float))
        else:
            ins_v.append(v + step_in)
            ins_u.append(u)
            out_v.append(v + step_out)
            out_u.append(u)
            us.append(u.astype(float))
            vs.append(v + 0.5)
    cat = np.concatenate
    return cat(us), cat(vs), (cat(ins_v), cat(ins_u)), (cat(out_v), cat(out_u))
