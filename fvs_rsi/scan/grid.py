"""The scan's viewpoints: a grid of camera poses relative to the hole (pure).

The paper's section III.B: d is the camera's distance from the hole along the hole axis z_h, l
its move along the hole's x axis x_h, θ and φ the camera's rotations about its own y and x axes.
In the hole frame (origin at the hole's centre, z into the wall, x = the reference direction,
base "down", projected onto the wall; paper-notes.md):

    T_hole_cam = [Rx(φ)·Ry(θ), (l, 0, −d)]

At θ = φ = 0 the camera's axes are the hole's: it looks along the hole axis into the wall from d
in front of it and l to the side, its x axis along x_h. Then it turns by φ about its x axis and
by θ about its new y axis. Read in this order, the hole pose in the camera frame

    T_cam_hole = T_hole_cam⁻¹,  R_cam_hole = Ry(−θ)·Rx(−φ)

has the KUKA angles a = 0, b = −θ, c = −φ exactly: it is a ``[target]`` the servo can drive to
as it stands (the servo controls x y z b c, not a).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from fvs_rsi.config import ScanConfig, TargetConfig
from fvs_rsi.control.servo import MAX_AXIS_TILT_DEG
from fvs_rsi.errors import FvsRsiError
from fvs_rsi.pose import invert, make_transform, matrix_to_pose, rot_x_deg, rot_y_deg

# The D435's usable depth range for this task (the paper: 0.3–3 m; kr120_d435.md).
CAMERA_MIN_RANGE_M = 0.3
CAMERA_MAX_RANGE_M = 3.0
# More viewpoints than this is a typing error (a step of 0.001), not a scan anyone can run.
MAX_VIEWPOINTS = 10_000
MAX_AXIS_VALUES = 200
# Range ends are compared with this slack, so 0.3 + 3·0.3 lands on 1.2 and 0.3 counts as 0.3.
_EPS = 1e-9

AXES = ("d_m", "l_m", "theta_deg", "phi_deg")


class GridError(FvsRsiError, ValueError):
    """A grid that cannot be scanned, phrased as one line naming the range and the problem."""


@dataclass(frozen=True, slots=True)
class Viewpoint:
    d_m: float
    l_m: float
    theta_deg: float
    phi_deg: float

    def t_hole_cam(self) -> np.ndarray:
        """The camera pose in the hole frame (metres)."""
        rot = rot_x_deg(self.phi_deg) @ rot_y_deg(self.theta_deg)
        return make_transform(rot, (self.l_m, 0.0, -self.d_m))

    def t_cam_hole(self) -> np.ndarray:
        """The hole pose the camera sees from here (metres): a = 0, b = −θ, c = −φ."""
        return invert(self.t_hole_cam())

    def target(self) -> TargetConfig:
        """This viewpoint as the servo's ``[target]``."""
        x, y, z, _, b, c = matrix_to_pose(self.t_cam_hole())
        return TargetConfig(x=x, y=y, z=z, b=b, c=c)

    def tilt_deg(self) -> float:
        """Angle between the optical axis and the hole axis: cos = cos θ·cos φ."""
        cos_tilt = math.cos(math.radians(self.theta_deg)) * math.cos(math.radians(self.phi_deg))
        return math.degrees(math.acos(max(-1.0, min(1.0, cos_tilt))))


@dataclass(frozen=True, slots=True)
class Grid:
    """The values on each axis; the viewpoints are their product, d slowest and φ fastest."""

    d_m: tuple[float, ...]
    l_m: tuple[float, ...]
    theta_deg: tuple[float, ...]
    phi_deg: tuple[float, ...]

    @property
    def axes(self) -> tuple[tuple[float, ...], ...]:
        return (self.d_m, self.l_m, self.theta_deg, self.phi_deg)

    @property
    def shape(self) -> tuple[int, int, int, int]:
        return (len(self.d_m), len(self.l_m), len(self.theta_deg), len(self.phi_deg))

    def viewpoints(self) -> list[Viewpoint]:
        return [Viewpoint(*values) for values in itertools.product(*self.axes)]

    def visiting_order(self) -> list[int]:
        """Indices into ``viewpoints()`` in a serpentine order: each step changes one value to
        its neighbour (φ, then θ, then l, then d), so a robot's moves stay short."""
        order: list[tuple[int, ...]] = [()]
        for n in self.shape:
            order = [
                (*prefix, i)
                for k, prefix in enumerate(order)
                for i in (range(n) if k % 2 == 0 else range(n - 1, -1, -1))
            ]
        return [int(np.ravel_multi_index(index, self.shape)) for index in order]


def axis_values(lo: float, hi: float, step: float) -> tuple[float, ...]:
    """lo, lo + step, ... up to hi inclusive (rounded to 1e-12, so 0.1·3 prints as 0.3).
    ``ScanConfig`` has already checked step > 0 and lo <= hi."""
    count = math.floor((hi - lo) / step + _EPS) + 1
    return tuple(round(lo + k * step, 12) + 0.0 for k in range(count))


def build_grid(scan: ScanConfig) -> Grid:
    """The grid of ``[scan]``; GridError if it is too big or leaves the camera's reach or the
    servo's range of tilts."""
    triples = (scan.d_m, scan.l_m, scan.theta_deg, scan.phi_deg)
    sizes = [math.floor((hi - lo) / step + _EPS) + 1 for lo, hi, step in triples]
    for name, size, (lo, hi, step) in zip(AXES, sizes, triples, strict=True):
        if size > MAX_AXIS_VALUES:
            raise GridError(
                f"scan.{name}: [{lo:g}, {hi:g}, {step:g}] gives {size} values; at most "
                f"{MAX_AXIS_VALUES} (check the step)"
            )
    if math.prod(sizes) > MAX_VIEWPOINTS:
        raise GridError(
            f"{' x '.join(map(str, sizes))} = {math.prod(sizes)} viewpoints; at most "
            f"{MAX_VIEWPOINTS} (check the steps)"
        )
    grid = Grid(*(axis_values(*t) for t in triples))
    d_near, d_far = min(grid.d_m), max(grid.d_m)
    if d_near < CAMERA_MIN_RANGE_M - _EPS:
        raise GridError(
            f"scan.d_m: d = {d_near:g} m is nearer than the camera's minimum range "
            f"{CAMERA_MIN_RANGE_M:g} m (it sees {CAMERA_MIN_RANGE_M:g}-{CAMERA_MAX_RANGE_M:g} m)"
        )
    l_wide = max(abs(v) for v in grid.l_m)
    if math.hypot(d_far, l_wide) > CAMERA_MAX_RANGE_M + _EPS:
        raise GridError(
            f"scan.d_m, scan.l_m: the hole would be {math.hypot(d_far, l_wide):.3g} m from the "
            f"camera (d = {d_far:g} m, l = {l_wide:g} m), beyond its range "
            f"{CAMERA_MAX_RANGE_M:g} m"
        )
    theta_wide = max(abs(v) for v in grid.theta_deg)
    phi_wide = max(abs(v) for v in grid.phi_deg)
    widest = Viewpoint(d_near, 0.0, theta_wide, phi_wide)
    if widest.tilt_deg() >= MAX_AXIS_TILT_DEG:
        raise GridError(
            f"scan.theta_deg, scan.phi_deg: theta = ±{theta_wide:g}, phi = ±{phi_wide:g} deg "
            f"tilt the camera {widest.tilt_deg():.0f} deg off the hole axis; the servo takes "
            f"less than {MAX_AXIS_TILT_DEG:g} deg"
        )
    return grid
