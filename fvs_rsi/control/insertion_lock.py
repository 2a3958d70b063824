"""The hole pose the insertion steers on, locked in BASE from frames taken at the standoff.

The D435 sees the hole best from the standoff (0.6 m): nearer, its speckle and mixed pixels
grow, and below about 0.3 m it sees nothing. While the tool moves in, the BASE-fused estimate
(control/fusion.py, a short running mean) keeps following those close frames and is then
frozen on the last of them when the camera goes blind, so the tool enters the wall on whatever
those last frames said. The hole does not move in BASE: the aligned phase instead collects
``frames`` estimates while the robot holds at the standoff, and once they agree (each within
``spread_mm`` of their mean across the axis and ``spread_deg`` of its axis) locks the hole as
their mean. Frames that disagree keep the window sliding (the insertion waits in aligned, it
does not start on a doubtful lock).

Only the position across the axis decides the agreement: at the wall the tip is where the
locked hole's origin is, so its distance from the true axis is the entry error; the depth
along the axis only moves the end of the path a little.

Mean: position arithmetic; rotation the projection of the summed matrices onto SO(3) (the
chordal mean; for estimates within a fraction of a degree it equals the geodesic one).
Pure: poses in, pose out.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from fvs_rsi.pose import make_transform


class HoleLock:
    def __init__(self, frames: int, spread_mm: float, spread_deg: float) -> None:
        self.frames = frames
        self._spread_m = spread_mm * 1e-3
        self._cos_spread = math.cos(math.radians(spread_deg))
        self._poses: deque[np.ndarray] = deque(maxlen=frames)
        self.locked: np.ndarray | None = None  # T_base_hole, once the frames agreed

    def clear(self) -> None:
        """The robot left the standoff band: the frames no longer describe a rest pose."""
        self._poses.clear()
        self.locked = None

    def add(self, t_base_hole: np.ndarray) -> np.ndarray | None:
        """One new estimate taken at the standoff; returns the lock once there is one (then
        it stays: later frames only check it, elsewhere)."""
        if self.locked is not None:
            return self.locked
        self._poses.append(t_base_hole)
        if len(self._poses) == self.frames:
            mean = mean_pose(list(self._poses))
            if all(self._agrees(mean, t) for t in self._poses):
                self.locked = mean
        return self.locked

    def _agrees(self, mean: np.ndarray, t: np.ndarray) -> bool:
        axis = mean[:3, 2]
        d = t[:3, 3] - mean[:3, 3]
        across_m = float(np.linalg.norm(d - float(d @ axis) * axis))
        return across_m <= self._spread_m and float(t[:3, 2] @ axis) >= self._cos_spread


def mean_pose(poses: list[np.ndarray]) -> np.ndarray:
    """The mean of nearby poses (4x4): positions averaged, rotations by the chordal mean."""
    u, _, vt = np.linalg.svd(sum(t[:3, :3] for t in poses))
    # det(U·Vᵀ) = −1 only for far-apart rotations; the sign fix keeps the result a rotation.
    fix = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(u @ vt)))])
    return make_transform(u @ fix @ vt, np.mean([t[:3, 3] for t in poses], axis=0))
