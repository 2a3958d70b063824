"""How close a servo run got to its goal, and when: the figures of a run's summary.json.

Shared by ``fvs-rsi simulate`` (ideal loop) and ``fvs-rsi demo`` (emulator + synthetic camera);
both hand in plain arrays, one value per cycle, on a time axis that starts when servoing starts.

The goal is D, the camera pose that sees the hole at T_des (features.py). Against it:
- position error: the distance from the camera's origin to D's origin, mm;
- axis error: the angle between the camera's optical axis and D's, deg (the rotation about the
  optical axis is not controlled, so it is not an error).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fvs_rsi.pose import angle_between_deg, invert

# (position mm, axis deg, summary key): the two "arrived" thresholds reported.
THRESHOLDS: tuple[tuple[float, float, str], ...] = (
    (10.0, 1.0, "time_to_10mm_1deg_s"),
    (1.0, 0.1, "time_to_1mm_0p1deg_s"),
)
_OPTICAL_AXIS = (0.0, 0.0, 1.0)


def pose_errors(t_cam_hole: np.ndarray, t_des: np.ndarray) -> tuple[float, float]:
    """(position error mm, axis error deg) of the camera seeing the hole at ``t_cam_hole``."""
    t_cam_d = t_cam_hole @ invert(t_des)
    return (
        float(np.linalg.norm(t_cam_d[:3, 3])) * 1e3,
        angle_between_deg(_OPTICAL_AXIS, t_cam_d[:3, 2]),
    )


def settling_time_s(
    t_s: np.ndarray,
    position_error_mm: np.ndarray,
    axis_error_deg: np.ndarray,
    max_mm: float,
    max_deg: float,
) -> float | None:
    """The first time from which both errors stay within the bounds to the end of the run
    (None if the run does not end inside them). NaN counts as outside."""
    inside = (np.asarray(position_error_mm) <= max_mm) & (np.asarray(axis_error_deg) <= max_deg)
    if inside.size == 0 or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    first = 0 if outside.size == 0 else int(outside[-1]) + 1
    return float(t_s[first])


def convergence_summary(
    t_s: np.ndarray,
    position_error_mm: np.ndarray,
    axis_error_deg: np.ndarray,
    step_mm: np.ndarray,
    step_deg: np.ndarray,
) -> dict[str, Any]:
    """converged, the settling times, the final errors and the largest step (per cycle) of a run.
    ``converged`` means the run ends within the tighter threshold (1 mm / 0.1°) and stays."""
    summary: dict[str, Any] = {
        key: settling_time_s(t_s, position_error_mm, axis_error_deg, mm, deg)
        for mm, deg, key in THRESHOLDS
    }
    summary["converged"] = summary[THRESHOLDS[-1][2]] is not None
    summary["final_position_error_mm"] = _final(position_error_mm)
    summary["final_axis_error_deg"] = _final(axis_error_deg)
    summary["max_step_mm"] = _max_finite(step_mm)
    summary["max_step_deg"] = _max_finite(step_deg)
    return summary


def _final(values: np.ndarray) -> float | None:
    """The run's last value (None if there is none or it is not finite)."""
    arr = np.asarray(values, dtype=float)
    return float(arr[-1]) if arr.size and math.isfinite(arr[-1]) else None


def _max_finite(values: np.ndarray) -> float | None:
    arr = np.asarray(values, dtype=float)
    arr = arr[np.isfinite(arr)]
    return float(arr.max()) if arr.size else None
