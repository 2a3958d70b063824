"""Pinhole intrinsics of a depth image (RealSense convention, no distortion).

Pixel (u, v) is the *centre* of column u, row v (what rs2_deproject_pixel_to_point assumes): its
ray in the camera frame (x right, y down, z forward) is ((u − ppx)/fx, (v − ppy)/fy, 1), so the
ray's z component is 1 and a depth value z scales it straight to the 3-D point. D435 depth has
zero distortion coefficients (Brown–Conrady with all zeros), so nothing else is needed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

_FIELDS = ("width", "height", "fx", "fy", "ppx", "ppy")


@dataclass(frozen=True, slots=True)
class Intrinsics:
    width: int
    height: int
    fx: float  # px
    fy: float  # px
    ppx: float  # px, principal point column
    ppy: float  # px, principal point row

    def __post_init__(self) -> None:
        if not (isinstance(self.width, int) and isinstance(self.height, int)):
            raise ValueError("intrinsics: width and height must be integers")
        if not (1 <= self.width <= 10000 and 1 <= self.height <= 10000):
            raise ValueError(f"intrinsics: bad image size {self.width}x{self.height}")
        for name in ("fx", "fy", "ppx", "ppy"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"intrinsics: {name} is not finite")
        if self.fx <= 0.0 or self.fy <= 0.0:
            raise ValueError("intrinsics: fx and fy must be > 0")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> Intrinsics:
        """From a JSON-style mapping {"width", "height", "fx", "fy", "ppx", "ppy"}."""
        if not isinstance(data, Mapping):
            raise ValueError("intrinsics: expected an object with " + ", ".join(_FIELDS))
        missing = [k for k in _FIELDS if k not in data]
        if missing:
            raise ValueError("intrinsics: missing " + ", ".join(missing))
        extra = sorted(set(data) - set(_FIELDS))
        if extra:
            raise ValueError("intrinsics: unknown key(s) " + ", ".join(extra))
        w, h = data["width"], data["height"]
        if (
            isinstance(w, bool)
            or isinstance(h, bool)
            or not (isinstance(w, int) and isinstance(h, int))
        ):
            raise ValueError("intrinsics: width and height must be integers")
        try:
            floats = {k: float(data[k]) for k in ("fx", "fy", "ppx", "ppy")}
        except (TypeError, ValueError):
            raise ValueError("intrinsics: fx, fy, ppx, ppy must be numbers") from None
        return cls(width=w, height=h, **floats)

    def to_dict(self) -> dict[str, float | int]:
        return {k: getattr(self, k) for k in _FIELDS}

    def ray_coordinates(self, dtype: type = np.float32) -> tuple[np.ndarray, np.ndarray]:
        """x/z of every column (shape (width,)) and y/z of every row (shape (height,))."""
        xn = (np.arange(self.width, dtype=np.float64) - self.ppx) / self.fx
        yn = (np.arange(self.height, dtype=np.float64) - self.ppy) / self.fy
        return xn.astype(dtype), yn.astype(dtype)

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Pixel coordinates (N, 2) of camera-frame points (N, 3) with z > 0."""
        p = np.asarray(points_cam, dtype=float)
        return np.column_stack(
            (self.fx * p[:, 0] / p[:, 2] + self.ppx, self.fy * p[:, 1] / p[:, 2] + self.ppy)
        )


def nominal_d435(width: int = 848, height: int = 480) -> Intrinsics:
    """A typical D435 depth unit's intrinsics for one of its modes (units vary: fx = fy within
    about ±2 px of these, principal point within a few px of the centre)."""
    # The modes are different crops/scalings of the 1280x800 imager, so fx is not simply
    # proportional to the width: 1280x720 -> 640, 848x480 -> 425, 640x480 -> 384 (measured units).
    table = {(1280, 720): 640.0, (848, 480): 425.0, (640, 480): 384.0, (640, 360): 320.0}
    f = table.get((width, height), 425.0 * width / 848.0)
    return Intrinsics(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)


D435_848X480 = nominal_d435(848, 480)
