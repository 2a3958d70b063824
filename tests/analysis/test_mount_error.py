"""Where a mount error puts the believed hole: the error itself, seen from the hole."""

from __future__ import annotations

import math

import numpy as np

from fvs_rsi.analysis.mount_error import believed_hole_error
from fvs_rsi.pose import make_transform, pose_to_matrix, rot_y_deg

BELIEVED = pose_to_matrix(0.08, 0.0, 0.0, 0.0, 90.0, 0.0)
T_CAM_HOLE = pose_to_matrix(0.0, 0.15, 0.6, 0.0, 0.0, 0.0)  # the paper's goal


def test_no_error_puts_the_hole_where_it_is() -> None:
    assert believed_hole_error(T_CAM_HOLE, BELIEVED, BELIEVED) == (0.0, 0.0)


def test_a_translation_error_moves_the_hole_by_as_much() -> None:
    true = BELIEVED @ make_transform(np.eye(3), (0.005, 0.0, 0.0))
    mm, deg = believed_hole_error(T_CAM_HOLE, BELIEVED, true)
    assert math.isclose(mm, 5.0, rel_tol=1e-9) and deg < 1e-9


def test_a_rotation_error_swings_the_hole_about_the_camera() -> None:
    # 1° about the camera's y axis: the hole 0.6 m ahead moves 2·0.6·sin(0.5°) sideways
    true = BELIEVED @ make_transform(rot_y_deg(1.0), (0.0, 0.0, 0.0))
    mm, deg = believed_hole_error(T_CAM_HOLE, BELIEVED, true)
    assert math.isclose(mm, 2e3 * 0.6 * math.sin(math.radians(0.5)), rel_tol=1e-9)
    assert math.isclose(deg, 1.0, rel_tol=1e-9)
