"""The tool the robot inserts, in the scene's ground truth: a cylinder of radius r ending at
the tip, its axis the tip frame's z (the insertion direction; the body lies behind the tip).

Collision with the wall of a Scene (sim/scene.py): the tool's axis crosses the wall slab
0 <= z_W <= thickness; at a plane z_W = const its cross-section is an ellipse with semi-axes r
and r/cos(tilt) around the axis's crossing point, so it stays within the hole of radius R iff
the crossing point's distance from the hole centre plus r/cos(tilt) is at most R (conservative
by the ellipse's orientation). Distance from the hole axis is convex along the tool's axis, so
the ends of the axis's stretch inside the slab (its faces, or the tip inside it) are the worst
points. Outside the wall's rectangle there is nothing to hit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.scene import Scene


@dataclass(frozen=True, slots=True)
class Peg:
    radius_m: float

    def collides(self, scene: Scene, t_world_tip: np.ndarray) -> bool:
        """Whether the tool, its tip at ``t_world_tip`` (z = insertion direction), touches the
        wall's material anywhere."""
        t_wall_world = np.linalg.inv(scene.t_world_wall)
        tip = t_wall_world[:3, :3] @ t_world_tip[:3, 3] + t_wall_world[:3, 3]
        axis = t_wall_world[:3, :3] @ t_world_tip[:3, 2]
        if tip[2] <= 0.0:
            return False  # the tip is still in front of the wall, the body behind it
        if axis[2] <= 1e-9:
            return True  # past the surface, pointing along or out of it: not in a hole
        reach = self.radius_m / axis[2]  # r / cos(tilt)
        for z in (0.0, min(tip[2], scene.thickness_m)):
            point = tip + (z - tip[2]) / axis[2] * axis
            if (
                abs(point[0]) > scene.width_m / 2 + reach
                or abs(point[1]) > scene.height_m / 2 + reach
            ):
                continue
            if not any(
                math.hypot(point[0] - h.x_m, point[1] - h.y_m) + reach <= h.radius_m
                for h in scene.holes
            ):
                return True
        return False
