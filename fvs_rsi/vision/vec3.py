"""3-vector arithmetic without numpy's per-call overhead (pure).

np.cross and np.linalg.norm spend several microseconds each on argument handling for one
3-vector; the detector calls them a dozen times a candidate. These do the same arithmetic in the
same order (np.cross: a1·b2 − a2·b1, ...; np.linalg.norm: sqrt of the vector's dot product with
itself), so the results are the same to the last bit.
"""

from __future__ import annotations

import math

import numpy as np


def cross3(a: np.ndarray, b: np.ndarray | tuple[float, float, float]) -> np.ndarray:
    """a × b of two 3-vectors (np.cross(a, b))."""
    return np.array(
        (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    )


def norm3(v: np.ndarray) -> float:
    """|v| of a float vector (float(np.linalg.norm(v)))."""
    flat = v.ravel(order="K")
    return math.sqrt(flat.dot(flat))
