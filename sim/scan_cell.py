"""The simulated cell for ``fvs-rsi scan``: the synthetic D435 at any viewpoint, the arm's reach.

- ``SyntheticViewpointCamera(vision)``: the ``[vision.synthetic]`` scene and camera, rendering
  fresh frames (with their ground truth) from a camera pose; picklable, so the scan's worker
  processes build it themselves. A new camera per call, seeded by the caller: the frames of one
  viewpoint do not depend on which viewpoints were rendered before.
- ``kr120_reach``: a workspace check for the scan, T_base_tcp -> why the KR 120 R2500 cannot be
  there (no IK solution, or every solution beyond an axis range), with BASE = the robot root.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fvs_rsi.config import VisionConfig
from fvs_rsi.vision.intrinsics import nominal_d435
from sim.d435 import SyntheticD435, SyntheticFrame, artifacts_from_config
from sim.kr120 import Kr120
from sim.robot_model import DEFAULT_START_AXES_DEG
from sim.scene import scene_from_config


@dataclass(frozen=True)
class SyntheticViewpointCamera:
    vision: VisionConfig

    def t_base_hole(self) -> np.ndarray:
        """The scene's true hole frame in BASE."""
        return scene_from_config(self.vision.synthetic).t_world_hole(0)

    def __call__(self, t_base_cam: np.ndarray, count: int, seed: int) -> Sequence[SyntheticFrame]:
        syn = self.vision.synthetic
        camera = SyntheticD435(
            intrinsics=nominal_d435(self.vision.width, self.vision.height),
            artifacts=artifacts_from_config(syn),
            seed=seed,
        )
        scene = scene_from_config(syn)
        return [camera.render(scene, t_base_cam) for _ in range(count)]


_ARM = Kr120()


def kr120_reach(t_base_tcp: np.ndarray) -> str | None:
    """None if some IK branch reaches the TCP pose (no tool: TCP = flange) within the axis
    ranges, else why not."""
    arm = _ARM
    solutions = arm.inverse_all(t_base_tcp, DEFAULT_START_AXES_DEG)
    if not solutions:
        return "is out of reach of the KR 120 R2500 (no IK solution)"
    for sol in solutions:
        if all(ax.min_deg <= q <= ax.max_deg for q, ax in zip(sol, arm.axes, strict=True)):
            return None
    return "needs an axis beyond its range on every arm configuration"
