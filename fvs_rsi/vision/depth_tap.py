"""A decimated copy of the depth frames, out of the vision worker for the live view/recording.

The depth frames live in the camera worker process; the service's telemetry wants one every
1/image_rate_hz to show. The worker thins the stream (Decimator), subsamples each kept frame by
STRIDE in both directions (848x480 → 212x120, 50 kB), converts it to millimetres (the unit of a
16UC1 depth image in Foxglove) and writes it into one slot of shared memory under a seqlock.
The service reads it at its telemetry pace, never on the 4 ms path: a copy of 50 kB in the
worker costs ~20 µs; nothing here blocks either side. A reader that meets a write in progress
gets None and looks again at the next pump.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

from fvs_rsi.decimator import Decimator
from fvs_rsi.vision.frames import DepthFrame
from fvs_rsi.vision.intrinsics import Intrinsics

__all__ = ["STRIDE", "DepthTap", "TappedDepth"]

STRIDE = 4
_MAX_PIXELS = (1280 // STRIDE) * (720 // STRIDE)  # the D435's largest depth mode
_LOCK = struct.Struct("<Q")
# seq, capture time s, width, height (subsampled), fx fy ppx ppy (subsampled, px),
# the detected rim: centre column, row and radius in subsampled px (NaN: no hole found)
_HEAD = struct.Struct("<QdII4d3d")
_DATA_AT = _LOCK.size + _HEAD.size
_SIZE = _DATA_AT + 2 * _MAX_PIXELS


@dataclass(frozen=True, slots=True)
class TappedDepth:
    seq: int
    capture_time_s: float  # host time.monotonic() of the capture
    depth_mm: np.ndarray  # (h, w) uint16, millimetres (0: no depth)
    intrinsics: Intrinsics  # of the subsampled image
    rim_px: tuple[float, float, float] | None  # detected rim centre u, v and radius, px


class DepthTap:
    """One per VisionWorker; it pickles into the spawned worker with its shared block."""

    def __init__(self, rate_hz: float, shared: Any = None) -> None:
        """``shared``: the block of another DepthTap (unpickling); None: a new one."""
        self.rate_hz = rate_hz
        self.shared: Any = (
            shared if shared is not None else mp.get_context("spawn").RawArray("B", _SIZE)
        )
        self._buf = memoryview(self.shared).cast("B")
        self._decimator = Decimator(rate_hz)
        self._seq = 0

    def __getstate__(self) -> dict:
        return {"rate_hz": self.rate_hz, "shared": self.shared}

    def __setstate__(self, state: dict) -> None:
        DepthTap.__init__(self, state["rate_hz"], state["shared"])

    # -- the worker's side ----------------------------------------------------------------------
    def offer(
        self, frame: DepthFrame, t_cam_hole: np.ndarray | None, radius_m: float | None
    ) -> bool:
        """Copy ``frame`` (subsampled) and what the detector found in it into the slot, if one
        is due at its capture time."""
        if not self._decimator.due(frame.capture_time_s):
            return False
        small = frame.depth[::STRIDE, ::STRIDE]
        h, w = small.shape
        if h * w > _MAX_PIXELS:
            return False
        mm = small if frame.depth_units_m == 1e-3 else small * (frame.depth_units_m * 1e3)
        k = frame.intrinsics
        fx, fy, ppx, ppy = k.fx / STRIDE, k.fy / STRIDE, k.ppx / STRIDE, k.ppy / STRIDE
        rim = (math.nan, math.nan, math.nan)
        if t_cam_hole is not None and radius_m is not None and t_cam_hole[2, 3] > 0.0:
            # Pinhole projection of the hole centre; the rim seen nearly face-on has radius f·r/z.
            x, y, z = t_cam_hole[:3, 3]
            rim = (fx * x / z + ppx, fy * y / z + ppy, fx * radius_m / z)
        self._seq += 1
        (count,) = _LOCK.unpack_from(self._buf, 0)
        _LOCK.pack_into(self._buf, 0, count + 1)  # odd: writing
        # A pixel centre at column u of the full image is at u / STRIDE in the subsampled one
        # (sampling starts at pixel 0), so the focal lengths and the principal point scale alike.
        _HEAD.pack_into(
            self._buf, _LOCK.size, self._seq, frame.capture_time_s, w, h, fx, fy, ppx, ppy, *rim
        )
        view = np.frombuffer(self.shared, dtype=np.uint16, count=h * w, offset=_DATA_AT)
        view[:] = np.clip(mm, 0, 65535).astype(np.uint16, copy=False).ravel()
        _LOCK.pack_into(self._buf, 0, count + 2)  # even: done
        return True

    # -- the service's side ---------------------------------------------------------------------
    def latest(self) -> TappedDepth | None:
        """The newest subsampled frame (a copy), or None if none yet or a write is under way."""
        (before,) = _LOCK.unpack_from(self._buf, 0)
        if before == 0 or before % 2:
            return None
        seq, capture_s, w, h, fx, fy, ppx, ppy, *rim = _HEAD.unpack_from(self._buf, _LOCK.size)
        if not 0 < w * h <= _MAX_PIXELS:
            return None
        data = np.frombuffer(self.shared, dtype=np.uint16, count=h * w, offset=_DATA_AT).copy()
        (after,) = _LOCK.unpack_from(self._buf, 0)
        if after != before:
            return None
        found = all(math.isfinite(v) for v in rim)
        return TappedDepth(
            seq,
            capture_s,
            data.reshape(h, w),
            Intrinsics(w, h, fx, fy, ppx, ppy),
            (rim[0], rim[1], rim[2]) if found else None,
        )
