"""What a mount error does: where the service then believes the hole is (pure).

The service puts the hole in BASE at RIst · M_believed · T_cam_hole, the view coming from the
camera at its true mount, RIst = T_base_hole · T_cam_hole⁻¹ · M_true⁻¹. So relative to the true
hole the believed one is T_cam_hole⁻¹ · M_true⁻¹ · M_believed · T_cam_hole: the mount error seen
from the hole. Its translation is where a tool sent to the hole would miss it.
"""

from __future__ import annotations

import numpy as np

from fvs_rsi.pose import angle_between_deg, invert


def believed_hole_error(
    t_cam_hole: np.ndarray, t_tcp_cam_believed: np.ndarray, t_tcp_cam_true: np.ndarray
) -> tuple[float, float]:
    """(mm, deg): the believed hole's centre from the true one, and its axis from the true
    axis, for a true camera that sees the hole at ``t_cam_hole``."""
    rel = invert(t_cam_hole) @ invert(t_tcp_cam_true) @ t_tcp_cam_believed @ t_cam_hole
    return float(np.linalg.norm(rel[:3, 3])) * 1e3, angle_between_deg(rel[:3, 2], (0.0, 0.0, 1.0))
