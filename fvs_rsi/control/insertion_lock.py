"""The hole pose the insertion steers on, locked in BASE from frames taken at the standoff.

The D435 sees the hole best from the standoff (0.6 m): nearer, its speckle and mixed pixels
grow, and below about 0.3 m it sees nothing. While the tool moves in, the BASE-fused estimate
(control/fusion.py, a short running mean) keeps following those close frames and is then
frozen on the last of them when the camera goes blind, so the tool enters the wall on whatever
those last frames said. The hole does not move in BASE: the aligned phase instead collects the
frames taken while the robot holds at the standoff and locks the hole as their mean once that
mean is known well enough.

What decides the entry error is the mean's error, not the spread of single frames: n frames of
per-frame scatter σ give a mean within σ/√n. So the lock is taken when, over a window of at
least ``min_frames`` (growing up to ``max_frames``, then sliding):

- the mean's standard error across the hole axis, √(λ_max(S)/n) with S the sample covariance
  (over n − 1) of the frames' offsets across the axis (metres, in the plane of the mean hole's
  x and y), is at most ``error_mm``; a camera twice as noisy locks after four times the frames;
- the mean axis's standard error (the same, of the axes' tilt components, radians) at most
  ``error_deg``;
- no frame is an outlier: none farther across the axis than ``outlier_mm`` from the line
  (below) through the others, none with its axis farther than ``outlier_deg`` from theirs. An
  outlier leaves the window for good (never averaged in: a jump, a frame of another hole), and
  the window waits for the next frame before it is judged again; more than one outlier in
  every 10 frames seen, and the window starts over (the frames are not one hole's);
- the window does not drift: on the least-squares line through its frames the mean lags the
  newest frame by at most 2 error bounds, and the line's slope is within 2 of its standard
  errors (a moving estimate is not one hole at rest). A drift too slow for that is not told
  from the noise: the slope of n frames is known to √(12/n³) σ, so in the 11-20 frames a
  lock takes under the D435's 0.5 mm, drifts up to about 3 mm/s at 30 fps can pass.

Two holes seen in turn: if their frames are outliers to each other, there are too many of them
and the window keeps starting over; if not (nearer than about ``outlier_mm``), a window shared
between them scatters by up to half their distance, and the largest scatter a window can lock
with is error_mm·√max_frames (config.py refuses it above outlier_mm / 2): two holes more than
``outlier_mm`` apart never lock on their midpoint (at outlier_mm the window's sample scatter
is on the edge). A lone frame of another hole is dropped.

The frames are the fusion's running mean (``smoothing_frames`` N, control/fusion.py), whose
successive values share frames: their scatter is √(2N − 1) times smaller than the frames' and
σ/√n of them would claim far more than they know; two holes in turn average to a mean that
barely moves. The running mean is undone first: x_k = x_{k−1} + (z_k − x_{k−1})/N gives back
z_k = interpolate(x_{k−1}, x_k, N), exactly (position linear, rotation geodesic, as fusion does).
The first estimate after a clear is only the start of that (not a frame); a frame the caller
missed (two accepted between two calls) comes back as a wrong, noisier one: more scatter and a
later lock, or an outlier.

Mean: position arithmetic; rotation the projection of the summed matrices onto SO(3) (the
chordal mean; for estimates within a fraction of a degree it equals the geodesic one).
Pure: poses in, pose out.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from fvs_rsi.pose import interpolate, make_transform

# A window at rest fits a line whose slope is within this many of its standard errors but for
# 5 % of windows (per direction; such a window just waits for more frames): beyond, the
# estimate is moving (docs/insertion.md, "Lock", for the drifts it lets through).
_DRIFT_SIGMAS = 2.0
# The mean's lag behind the newest frame (on the line through the window), in error bounds:
# above the most, no lock; under the least, no test.
_MAX_LAG = 2.0
_NEGLIGIBLE_LAG = 0.1
# At most one outlier in this many frames: more, and the frames are not one hole's (two holes
# seen in turn would otherwise keep whichever the window began with and drop the other's).
_FRAMES_PER_OUTLIER = 10


class HoleLock:
    def __init__(
        self,
        min_frames: int,
        max_frames: int,
        error_mm: float,
        error_deg: float,
        outlier_mm: float,
        outlier_deg: float,
        smoothing_frames: int = 1,
    ) -> None:
        self.min_frames = min_frames
        self._error_m = error_mm * 1e-3
        self._error_rad = math.radians(error_deg)
        self._outlier_m = outlier_mm * 1e-3
        self._outlier_rad = math.radians(outlier_deg)
        self._smoothing = smoothing_frames
        self._frames: deque[np.ndarray] = deque(maxlen=max_frames)
        self._outlier: deque[bool] = deque(maxlen=max_frames)  # each recent frame's verdict
        self._fused: np.ndarray | None = None  # the last running-mean value seen
        self.locked: np.ndarray | None = None  # T_base_hole, once the mean was known well enough

    @property
    def frames(self) -> int:
        """Frames in the window now."""
        return len(self._frames)

    def clear(self) -> None:
        """The robot left the standoff band: the frames no longer describe a rest pose."""
        self._frames.clear()
        self._outlier.clear()
        self._fused = None
        self.locked = None

    def add(self, t_base_hole: np.ndarray) -> np.ndarray | None:
        """The fusion's next estimate (T_base_hole) taken at the standoff; returns the lock once
        there is one (then it stays: later frames only check it, elsewhere)."""
        if self.locked is not None:
            return self.locked
        if not np.isfinite(t_base_hole).all():
            # Nothing to average, nor to undo the running mean from: an outlier, and the next
            # estimate starts the undoing again.
            self._fused = None
            self._drop(np.zeros(self.frames, dtype=bool))
            return None
        before, self._fused = self._fused, t_base_hole
        if before is None:
            return None
        self._frames.append(interpolate(before, t_base_hole, float(self._smoothing)))
        stats = _WindowStats(list(self._frames))
        outliers = stats.outliers(self._outlier_m, self._outlier_rad)
        if outliers.any():
            self._drop(outliers)
            return None
        self._outlier.append(False)
        if self.frames >= self.min_frames and stats.settled(self._error_m, self._error_rad):
            self.locked = stats.mean
        return self.locked

    def _drop(self, outliers: np.ndarray) -> None:
        """An outlier came: the window's outliers leave it for good, the rest is judged on its
        own next time; too many in the frames seen, and nothing in the window is trusted."""
        self._outlier.append(True)
        kept = [t for t, out in zip(self._frames, outliers, strict=True) if not out]
        self._frames.clear()
        seen = len(self._outlier)
        if sum(self._outlier) <= -(-seen // _FRAMES_PER_OUTLIER):
            self._frames.extend(kept)
        else:
            self._outlier.clear()


class _WindowStats:
    """A window's mean and, in frame order, each frame's offset from it across the mean axis
    (metres, along the mean hole's x and y) and its axis's tilt (radians, the same components),
    each with the least-squares line through it against the frame index (centred)."""

    def __init__(self, frames: list[np.ndarray]) -> None:
        self.mean = mean_pose(frames)
        basis = self.mean[:3, :2]  # the mean hole's x and y: across its axis
        positions = np.array([t[:3, 3] for t in frames])
        x = np.arange(len(frames)) - 0.5 * (len(frames) - 1)
        self.across = _Line(x, (positions - self.mean[:3, 3]) @ basis)
        self.tilt = _Line(x, np.array([t[:3, 2] for t in frames]) @ basis)

    def outliers(self, outlier_m: float, outlier_rad: float) -> np.ndarray:
        """Which frames lie farther than the caps from the line through the others."""
        return (self.across.deleted() > outlier_m) | (self.tilt.deleted() > outlier_rad)

    def settled(self, error_m: float, error_rad: float) -> bool:
        """The mean's standard errors within the bounds and no drift."""
        return self.across.settled(error_m) and self.tilt.settled(error_rad)


class _Line:
    """n 2-vectors against the frame index x (centred): the least-squares line's slope and
    the residuals from it."""

    def __init__(self, x: np.ndarray, values: np.ndarray) -> None:
        self.x = x
        self.sxx = float(x @ x)
        self.values = values
        self.slope = (x @ values) / self.sxx if self.sxx > 0.0 else np.zeros(2)
        self.residuals = values - values.mean(axis=0) - np.outer(x, self.slope)

    def deleted(self) -> np.ndarray:
        """Each frame's distance from the line fitted without it: its residual over 1 − h,
        h = 1/n + x²/Σx² its leverage. Against the line, not the mean: a drift's oldest frames
        are not outliers to be dropped (which would keep the window short and the drift
        unseen), the drift test sees them."""
        n = len(self.values)
        if n < 3:
            return np.zeros(n)
        leverage = 1.0 / n + self.x**2 / self.sxx
        return np.hypot(self.residuals[:, 0], self.residuals[:, 1]) / (1.0 - leverage)

    def settled(self, error: float) -> bool:
        """√(λ_max(S)/n) ≤ error, S the sample covariance over n − 1; and the slope within
        _DRIFT_SIGMAS of its standard error √(λ_max(S_r)/Σx²), S_r the residuals' over n − 2
        (or too small to matter)."""
        n = len(self.values)
        variance = float(np.linalg.eigvalsh(np.cov(self.values, rowvar=False))[-1])
        if not variance / n <= error * error:
            return False
        slope_sq = float(self.slope @ self.slope)
        # The mean lags the newest frame by b·(n − 1)/2 on the line: over _MAX_LAG bounds, the
        # lock would be that far behind the estimate (a short window cannot tell a slow drift
        # from the noise, but it can bound what the drift would cost); under a tenth of the
        # bound it does not matter (and a noise-free window's slope is rounding, no test of it
        # means anything).
        lag_sq = slope_sq * (0.5 * (n - 1)) ** 2
        if lag_sq > (_MAX_LAG * error) ** 2:
            return False
        if lag_sq <= (_NEGLIGIBLE_LAG * error) ** 2:
            return True
        r = self.residuals
        residual_var = float(np.linalg.eigvalsh(r.T @ r / (n - 2))[-1])
        return slope_sq <= _DRIFT_SIGMAS**2 * residual_var / self.sxx


def mean_pose(poses: list[np.ndarray]) -> np.ndarray:
    """The mean of nearby poses (4x4): positions averaged, rotations by the chordal mean."""
    u, _, vt = np.linalg.svd(sum(t[:3, :3] for t in poses))
    # det(U·Vᵀ) = −1 only for far-apart rotations; the sign fix keeps the result a rotation.
    fix = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(u @ vt)))])
    return make_transform(u @ fix @ vt, np.mean([t[:3, 3] for t in poses], axis=0))
