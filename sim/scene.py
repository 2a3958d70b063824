"""What the synthetic D435 looks at: a flat wall with round through-holes, a back wall, clutter.

Wall frame W (a 4x4 pose in the world, which is the robot BASE for the service): origin on the
wall's front surface, z the wall normal pointing *into* the wall (away from a viewer in front of
it), x and y in the surface. The wall is the slab 0 <= z_W <= thickness over the rectangle
|x_W| <= width/2, |y_W| <= height/2; each hole is a cylinder through the slab along z_W. An
optional back wall is the infinite plane z_W = back_wall_m behind the front surface (what the
camera sees through a hole; without it the hole shows nothing, i.e. no depth). Clutter is spheres.

The true hole frame of hole i follows the convention of paper-notes.md (origin at the hole centre
on the front surface, z into the wall, x = the world reference direction projected onto the wall),
built by fvs_rsi.vision.hole_frame so measurement and truth share one definition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fvs_rsi.config import SyntheticVisionConfig
from fvs_rsi.vision.hole_frame import hole_frame

# Base −Z ("down"): the service's reference direction for the hole's x axis.
BASE_DOWN = (0.0, 0.0, -1.0)


@dataclass(frozen=True, slots=True)
class Hole:
    x_m: float  # centre in the wall frame
    y_m: float
    radius_m: float


@dataclass(frozen=True, slots=True)
class Sphere:
    centre_m: tuple[float, float, float]  # in the world frame
    radius_m: float


@dataclass(frozen=True, slots=True)
class Scene:
    t_world_wall: np.ndarray
    width_m: float = 2.0
    height_m: float = 2.0
    holes: tuple[Hole, ...] = (Hole(0.0, 0.0, 0.02),)
    thickness_m: float = 0.01
    back_wall_m: float | None = 0.5
    clutter: tuple[Sphere, ...] = ()
    reference_dir_world: tuple[float, float, float] = BASE_DOWN
    back_wall_tilt_deg: float = 0.0  # the back wall turned about the wall's x axis

    def __post_init__(self) -> None:
        t = np.array(self.t_world_wall, dtype=float)
        if t.shape != (4, 4) or not np.all(np.isfinite(t)):
            raise ValueError("t_world_wall must be a finite 4x4 transform")
        if self.width_m <= 0.0 or self.height_m <= 0.0 or self.thickness_m < 0.0:
            raise ValueError("wall size must be > 0 and thickness >= 0")
        if self.back_wall_m is not None and self.back_wall_m <= self.thickness_m:
            raise ValueError("the back wall must lie behind the wall's back face")
        if not abs(self.back_wall_tilt_deg) < 80.0:
            raise ValueError("back wall tilt must be within ±80°")
        for hole in self.holes:
            if hole.radius_m <= 0.0:
                raise ValueError("hole radius must be > 0")
        t.setflags(write=False)
        object.__setattr__(self, "t_world_wall", t)

    def t_world_hole(self, index: int = 0) -> np.ndarray:
        """The true hole frame of hole ``index`` in the world (paper-notes.md convention)."""
        hole = self.holes[index]
        t = self.t_world_wall
        centre = t[:3, :3] @ np.array([hole.x_m, hole.y_m, 0.0]) + t[:3, 3]
        return hole_frame(centre, t[:3, 2], np.array(self.reference_dir_world))


def single_hole_scene(
    t_world_hole: np.ndarray,
    radius_m: float,
    width_m: float = 2.0,
    height_m: float = 2.0,
    back_wall_m: float | None = 0.5,
    thickness_m: float = 0.01,
    reference_dir_world: tuple[float, float, float] = BASE_DOWN,
    back_wall_tilt_deg: float = 0.0,
) -> Scene:
    """A wall centred on one hole whose frame (z into the wall) is ``t_world_hole``."""
    return Scene(
        t_world_wall=t_world_hole,
        width_m=width_m,
        height_m=height_m,
        holes=(Hole(0.0, 0.0, radius_m),),
        thickness_m=thickness_m,
        back_wall_m=back_wall_m,
        reference_dir_world=reference_dir_world,
        back_wall_tilt_deg=back_wall_tilt_deg,
    )


def scene_from_config(cfg: SyntheticVisionConfig) -> Scene:
    """The ``[vision.synthetic]`` scene: hole pose in BASE, its radius, the wall, the back wall."""
    h = cfg.hole
    width_m, height_m = cfg.wall_size_m
    return single_hole_scene(
        h.matrix(),
        cfg.hole_radius,
        width_m=width_m,
        height_m=height_m,
        back_wall_m=cfg.back_wall_m,
        back_wall_tilt_deg=cfg.back_wall_tilt_deg,
    )
