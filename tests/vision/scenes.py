"""Views of synthetic walls for the vision tests (camera frame = world frame unless moved)."""

from __future__ import annotations

import numpy as np

from fvs_rsi.pose import abc_to_matrix, make_transform
from sim.d435 import REALISTIC, DepthArtifacts, SyntheticD435, SyntheticFrame
from sim.scene import Hole, Scene

CAMERA_DOWN = (0.0, 1.0, 0.0)
D435_ARTIFACTS = REALISTIC  # the defaults, named: the tests say what they render with


def wall_ahead(
    dist_m: float,
    holes: tuple[Hole, ...] = (Hole(0.0, 0.0, 0.02),),
    b_deg: float = 0.0,
    c_deg: float = 0.0,
    **kwargs,
) -> Scene:
    """A wall dist_m in front of a camera at the world origin (looking along +z), turned by
    b about y and c about x; hole positions in the wall frame."""
    t = make_transform(abc_to_matrix(0.0, b_deg, c_deg), (0.0, 0.0, dist_m))
    return Scene(t_world_wall=t, holes=holes, reference_dir_world=CAMERA_DOWN, **kwargs)


def shot(
    scene: Scene,
    seed: int = 0,
    artifacts: DepthArtifacts = D435_ARTIFACTS,
    t_world_cam: np.ndarray | None = None,
) -> SyntheticFrame:
    cam = SyntheticD435(artifacts=artifacts, seed=seed)
    return cam.render(scene, np.eye(4) if t_world_cam is None else t_world_cam)
