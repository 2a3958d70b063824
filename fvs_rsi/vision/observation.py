"""What the vision worker tells the service about one camera frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class HoleObservation:
    seq: int  # 1, 2, ... per published frame (continues across worker restarts)
    capture_time_s: float  # host time.monotonic() of the frame's capture
    found: bool
    reason: str | None  # why not found (fvs_rsi.vision.detector.REASONS)
    t_cam_hole: np.ndarray | None  # 4x4, metres: the hole frame in the camera frame
    radius_m: float | None
    quality: float  # overall score in [0, 1]
