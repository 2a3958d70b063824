"""The tool's collision with the wall, from the scene's ground truth (issue #16)."""

from __future__ import annotations

import numpy as np

from fvs_rsi.pose import pose_to_matrix
from sim.scene import single_hole_scene
from sim.tool import Peg

HOLE = pose_to_matrix(2.0, 0.0, 1.0, 0.0, 90.0, 0.0)  # z into the wall = world +X
SCENE = single_hole_scene(HOLE, 0.02)
PEG = Peg(0.008)


def _tip(x_mm: float, y_mm: float, depth_mm: float, b_deg: float = 0.0) -> np.ndarray:
    return HOLE @ pose_to_matrix(x_mm * 1e-3, y_mm * 1e-3, depth_mm * 1e-3, 0.0, b_deg, 0.0)


def test_on_the_axis_through_the_hole_is_no_collision() -> None:
    for depth_mm in (-600.0, 0.0, 5.0, 50.0):
        assert not PEG.collides(SCENE, _tip(0.0, 0.0, depth_mm))
    assert not PEG.collides(SCENE, _tip(11.9, 0.0, 50.0))  # 11.9 + 8 < 20 mm


def test_off_the_axis_or_tilted_past_the_rim_is_a_collision() -> None:
    assert PEG.collides(SCENE, _tip(12.1, 0.0, 50.0))  # 12.1 + 8 > 20 mm
    assert PEG.collides(SCENE, _tip(0.0, 12.1, 0.5))  # the tip just past the surface
    assert not PEG.collides(SCENE, _tip(0.0, 12.1, -0.5))  # not yet at it
    assert PEG.collides(SCENE, _tip(0.0, 0.0, 5.0, b_deg=90.0))  # along the surface
    # Tilted, the cross-section widens (8/cos 60° = 16 mm) and the axis swings through the slab.
    assert PEG.collides(SCENE, _tip(6.0, 0.0, 50.0, b_deg=60.0))
    # Beside the wall (2 m wide) there is nothing to hit.
    assert not PEG.collides(SCENE, _tip(1100.0, 0.0, 50.0))
