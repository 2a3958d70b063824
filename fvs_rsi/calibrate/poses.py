"""The camera poses a calibration visits around the hole, as scan viewpoints (pure).

Spread so that every mount direction shows in the observations: distances over 0.45–0.9 m (the
camera's depth is good there and the whole rim stays in view) and tilts up to ±25° about the
camera's x and y axes, laid out like a sunflower's seeds (each pose at the golden angle from
the last, radius growing with the square root of its index: even cover of the disk of tilts for
any N).

Why the tilts reach 25°: the mount's offset along the optical axis (t_z) is seen only through
them. Moving t_z by δ moves the camera by δ along its own axis, which, across views tilted by
θ_i, shows as lateral offsets δ·sin θ_i of the hole's centre; so any lateral error of the
detector that grows with the tilt (a view-dependent bias of 0.2-0.3 mm: the bore seen a little
obliquely, the stereo shadow's edge) comes out as a t_z error of about bias / sin θ. With 15°
the bundled calibration's estimate was 0.75-0.99 mm off (mostly along z, 3 runs, 15 poses x 3
frames, realistic D435); with 25°, 0.30-0.62 mm (5 runs). 25° is the steepest view at which the
detector is specified (issue 11) and keeps the rim in view at 0.45 m.

Rotations about the optical axis are not among them: the servo does not control that rotation
(the paper's feature vector has no a), so the roll stays what the robot started with. The list
is sorted by distance, so that the robot's moves between poses stay short.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fvs_rsi.scan.grid import Viewpoint

D_RANGE_M = (0.45, 0.9)
MAX_TILT_DEG = 25.0
_GOLDEN_ANGLE_RAD = math.pi * (3.0 - math.sqrt(5.0))


def calibration_viewpoints(count: int) -> list[Viewpoint]:
    """``count`` viewpoints on the hole's axis (l = 0), nearest first."""
    if count < 1:
        raise ValueError(f"need at least one pose (got {count})")
    d_lo, d_hi = D_RANGE_M
    out = []
    for i in range(count):
        tilt = MAX_TILT_DEG * math.sqrt((i + 0.5) / count)
        angle = i * _GOLDEN_ANGLE_RAD
        # distances in a second, unrelated low-discrepancy order, so distance and tilt decorrelate
        frac = (i * 0.7548776662466927) % 1.0 if count > 1 else 0.5
        out.append(
            Viewpoint(
                d_m=d_lo + (d_hi - d_lo) * frac,
                l_m=0.0,
                theta_deg=tilt * math.cos(angle),
                phi_deg=tilt * math.sin(angle),
            )
        )
    return sorted(out, key=lambda vp: vp.d_m)


@dataclass(frozen=True)
class PoseList:
    """The calibration's viewpoints as a route for the scan through RSI, visited in order."""

    items: tuple[Viewpoint, ...]

    @property
    def shape(self) -> tuple[int]:
        return (len(self.items),)

    def viewpoints(self) -> list[Viewpoint]:
        return list(self.items)

    def visiting_order(self) -> list[int]:
        return list(range(len(self.items)))
