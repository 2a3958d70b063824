"""The live D435: an rs.pipeline streaming depth (Z16) at the configured size and rate.

Intrinsics and depth units come from each frame (frames.py), i.e. from the device's own
calibration. Optional post-processing filters run in librealsense before the detector: spatial
and temporal smoothing lower the noise on the wall; decimation shrinks the image (and the
intrinsics with it). Hole filling is deliberately not offered: it would paint over the very hole
the detector looks for. Without hardware this module cannot run; tests stop at its set-up.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import pyrealsense2 as rs

from fvs_rsi.vision.frames import DepthFrame, PoseGetter, depth_frame_to_array

FILTERS = {
    "decimation": rs.decimation_filter,
    "spatial": rs.spatial_filter,
    "temporal": rs.temporal_filter,
}
_WAIT_MS = 1000


class RealSenseSource:
    def __init__(
        self, width: int, height: int, fps: int, filters: Sequence[str] = (), serial: str = ""
    ) -> None:
        unknown = [f for f in filters if f not in FILTERS]
        if unknown:
            raise ValueError(f"unknown librealsense filter(s): {', '.join(unknown)}")
        self.width, self.height, self.fps = width, height, fps
        self.serial = serial
        self._filters = [FILTERS[name]() for name in filters]
        self._pipeline: rs.pipeline | None = None

    def start(self) -> None:
        config = rs.config()
        if self.serial:
            config.enable_device(self.serial)
        config.enable_stream(rs.stream.depth, self.width, self.height, rs.format.z16, self.fps)
        pipeline = rs.pipeline()
        try:
            pipeline.start(config)
        except RuntimeError as exc:
            raise RuntimeError(
                f"cannot start the RealSense depth stream {self.width}x{self.height} Z16 "
                f"@ {self.fps} fps: {exc}"
            ) from None
        self._pipeline = pipeline

    @property
    def finished(self) -> bool:
        return False

    def next_frame(self, camera_pose: PoseGetter | None = None) -> DepthFrame | None:
        if self._pipeline is None:
            return None
        # Releases the GIL while it waits (recent wrappers).
        ok, frames = self._pipeline.try_wait_for_frames(_WAIT_MS)
        arrival = time.monotonic()
        if not ok:
            return None
        depth = frames.get_depth_frame()
        if not depth:
            return None
        frame: rs.frame = depth
        for f in self._filters:
            frame = f.process(frame)
        return depth_frame_to_array(frame.as_depth_frame(), arrival_s=arrival)

    def stop(self) -> None:
        if self._pipeline is not None:
            self._pipeline.stop()
            self._pipeline = None
