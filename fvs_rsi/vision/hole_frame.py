"""The hole frame from its centre, its axis and a reference direction (paper-notes.md, Frames).

A round hole fixes only its centre and its axis; its rotation about the axis comes from a
reference direction fixed in the robot base (default base −Z, "down"): the hole frame's x axis is
that direction's projection onto the wall plane, z is the axis pointing *into* the wall, and
y = z × x completes a right-handed frame. The detector and the synthetic scene both build the
frame here, so the measured and the true pose follow one convention.
"""

from __future__ import annotations

import numpy as np

from fvs_rsi.errors import FvsRsiError
from fvs_rsi.vision.vec3 import cross3, norm3

# Below this length of the reference direction's in-plane part (sine of its angle to the axis,
# about 3°) the projection is dominated by noise and the x axis is not defined.
MIN_REFERENCE_IN_PLANE = 0.05


class ReferenceParallelError(FvsRsiError, ValueError):
    """The reference direction is (nearly) parallel to the hole axis."""


def hole_frame(
    centre: np.ndarray, axis_into_wall: np.ndarray, reference_dir: np.ndarray
) -> np.ndarray:
    """4x4 pose of the hole frame in the frame the three vectors are given in."""
    z = np.asarray(axis_into_wall, dtype=float)
    z = z / norm3(z)
    ref = np.asarray(reference_dir, dtype=float)
    norm_ref = norm3(ref)
    if not np.isfinite(norm_ref) or norm_ref == 0.0:
        raise ValueError("reference direction must be a finite non-zero vector")
    ref = ref / norm_ref
    x = ref - (ref @ z) * z
    in_plane = norm3(x)
    if in_plane < MIN_REFERENCE_IN_PLANE:
        raise ReferenceParallelError("reference direction is parallel to the hole axis")
    x /= in_plane
    t = np.eye(4)
    t[:3, 0] = x
    t[:3, 1] = cross3(z, x)
    t[:3, 2] = z
    t[:3, 3] = centre
    return t
