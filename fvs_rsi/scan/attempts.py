"""One detection attempt judged, and the attempts at one viewpoint summed up (pure).

An attempt *succeeds* when the detector found a hole with a quality the service would use
(``[vision] min_quality``): that is what the servo needs from a viewpoint, and it can be judged
on the real cell, where there is no ground truth. Where the truth is known (the synthetic camera,
the emulator) the successful attempts are also measured against it: the position error of the
hole's centre and the angle between the measured and the true hole axis.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fvs_rsi.pose import angle_between_deg
from fvs_rsi.scan.grid import Viewpoint


@dataclass(frozen=True, slots=True)
class Attempt:
    success: bool  # found, with quality >= min_quality
    detected: bool  # the detector found a hole at all (whatever its quality)
    quality: float  # the detector's score, 0..1 (0 when nothing was found)
    position_error_m: float | None  # |t_measured − t_true|, when the truth is known
    axis_error_deg: float | None  # angle between the measured and the true hole axis
    in_view: bool | None  # the true hole's whole rim was in the image (synthetic camera)


def judge_attempt(
    found: bool,
    quality: float,
    t_cam_hole: np.ndarray | None,
    min_quality: float,
    truth: np.ndarray | None = None,
    in_view: bool | None = None,
) -> Attempt:
    """One attempt from what the detector said (and the true T_cam_hole, if known)."""
    detected = bool(found) and t_cam_hole is not None and bool(np.all(np.isfinite(t_cam_hole)))
    quality = float(quality) if detected and math.isfinite(quality) else 0.0
    pos_err = axis_err = None
    if detected and truth is not None and t_cam_hole is not None:
        pos_err = float(np.linalg.norm(t_cam_hole[:3, 3] - truth[:3, 3]))
        axis_err = angle_between_deg(t_cam_hole[:3, 2], truth[:3, 2])
    return Attempt(
        detected and quality >= min_quality, detected, quality, pos_err, axis_err, in_view
    )


@dataclass(frozen=True, slots=True)
class ViewpointResult:
    viewpoint: Viewpoint
    attempts: int
    found: int  # successful attempts
    mean_quality: float | None  # over the attempts that detected a hole
    position_error_mm: float | None  # mean over the successful attempts (truth known)
    position_error_max_mm: float | None
    axis_error_deg: float | None
    axis_error_max_deg: float | None
    in_view: float | None  # share of the attempts with the hole in view (truth known)

    @property
    def success_rate(self) -> float:
        return self.found / self.attempts if self.attempts else 0.0


def summarise(viewpoint: Viewpoint, attempts: Sequence[Attempt]) -> ViewpointResult:
    good = [a for a in attempts if a.success]
    qualities = [a.quality for a in attempts if a.detected]
    pos_mm = [a.position_error_m * 1e3 for a in good if a.position_error_m is not None]
    axis = [a.axis_error_deg for a in good if a.axis_error_deg is not None]
    views = [a.in_view for a in attempts if a.in_view is not None]
    return ViewpointResult(
        viewpoint=viewpoint,
        attempts=len(attempts),
        found=len(good),
        mean_quality=_mean(qualities),
        position_error_mm=_mean(pos_mm),
        position_error_max_mm=max(pos_mm) if pos_mm else None,
        axis_error_deg=_mean(axis),
        axis_error_max_deg=max(axis) if axis else None,
        in_view=_mean([float(v) for v in views]),
    )


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None
