"""Depth arrays injected through rs.software_device, so they come out as real rs frames.

What this needs to work (pyrealsense2 2.55–2.59, see kr120_d435.md): a Z16 video stream with the
intrinsics on a software sensor, the read-only ``depth_units`` option on that sensor (without it
``get_units`` reads 0), and a *new* rs.software_video_frame for every frame (reusing one
segfaults). Frames are taken from an rs.syncer, as a pipeline would deliver them.

Recording: with ``record_to`` the device is wrapped in an rs.recorder (2.58+ writes .db3); the
recorder's sensor is the one opened and started, frames are still pushed into the software
sensor, and the file is complete once ``close()`` has released the recorder.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyrealsense2 as rs

from fvs_rsi.vision.intrinsics import Intrinsics

_WAIT_MS = 1000


class SoftwareDepthCamera:
    def __init__(
        self,
        intrinsics: Intrinsics,
        depth_units_m: float = 0.001,
        fps: int = 30,
        record_to: str | Path | None = None,
    ) -> None:
        self.intrinsics = intrinsics
        self._device = rs.software_device()
        self._sensor = self._device.add_sensor("Depth")
        intr = rs.intrinsics()
        intr.width, intr.height = intrinsics.width, intrinsics.height
        intr.fx, intr.fy, intr.ppx, intr.ppy = (
            intrinsics.fx,
            intrinsics.fy,
            intrinsics.ppx,
            intrinsics.ppy,
        )
        intr.model = rs.distortion.brown_conrady
        intr.coeffs = [0.0] * 5
        stream = rs.video_stream()
        stream.type = rs.stream.depth
        stream.index, stream.uid = 0, 0
        stream.width, stream.height = intrinsics.width, intrinsics.height
        stream.fps = fps
        stream.bpp = 2
        stream.fmt = rs.format.z16
        stream.intrinsics = intr
        self._profile = self._sensor.add_video_stream(stream).as_video_stream_profile()
        self._sensor.add_read_only_option(rs.option.depth_units, depth_units_m)
        self._recorder = rs.recorder(str(record_to), self._device) if record_to else None
        self._active = self._recorder.query_sensors()[0] if self._recorder else self._sensor
        self._syncer = rs.syncer()
        self._active.open(self._profile)
        self._active.start(self._syncer)
        self._open = True

    def push(self, depth: np.ndarray, timestamp_ms: float, frame_number: int) -> rs.depth_frame:
        """Inject one Z16 image (stamped ``timestamp_ms`` on the system clock) and return the
        depth frame librealsense makes of it."""
        h, w = self.intrinsics.height, self.intrinsics.width
        if depth.shape != (h, w) or depth.dtype != np.uint16:
            raise ValueError(f"expected a {w}x{h} uint16 image, got {depth.shape} {depth.dtype}")
        pixels = np.ascontiguousarray(depth)
        frame = rs.software_video_frame()  # a new one every time: reuse segfaults
        frame.pixels = pixels
        frame.stride = w * 2
        frame.bpp = 2
        frame.timestamp = float(timestamp_ms)
        frame.domain = rs.timestamp_domain.system_time
        frame.frame_number = int(frame_number)
        frame.profile = self._profile
        self._sensor.on_video_frame(frame)
        frames = self._syncer.wait_for_frames(_WAIT_MS)
        return frames.get_depth_frame()

    def close(self) -> None:
        if not self._open:
            return
        self._open = False
        self._active.stop()
        self._active.close()
        # Releasing the recorder finishes the file.
        self._recorder = None
        self._active = None

    def __enter__(self) -> SoftwareDepthCamera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
