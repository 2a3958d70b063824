"""The synthetic D435 as a frame source for the vision worker.

Each frame is rendered from the camera pose the worker hands in (the newest TCP pose the service
published, times the camera mount), pushed through rs.software_device, and read back with the
same code as a real camera's frames (fvs_rsi.vision.frames): intrinsics, depth units and the
timestamp come out of librealsense. The frame is stamped with the pose's time (mapped to the
wall clock with one fixed offset, so it maps back to within a microsecond); its capture time is
exactly the time of the TCP pose it was rendered from. Frames are paced at the configured rate.

With ``[vision.synthetic] mount`` set, the camera is not where the service believes: the pose
handed in (TCP · believed mount) is moved to TCP · true mount before rendering, so a calibration
error shows as the service would meet it on a real cell.

The composition root passes ``SyntheticSourceFactory(settings.vision, settings.camera.mount)``
to ``VisionWorker(..., source_factory=...)``; it pickles, and builds the source in the worker.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from fvs_rsi.config import PoseConfig, VisionConfig
from fvs_rsi.pose import invert
from fvs_rsi.vision.frames import (
    CameraPose,
    DepthFrame,
    PoseGetter,
    depth_frame_to_array,
    wall_minus_monotonic_s,
)
from fvs_rsi.vision.intrinsics import nominal_d435
from fvs_rsi.vision.software_device import SoftwareDepthCamera
from sim.d435 import SyntheticD435, artifacts_from_config
from sim.scene import Scene, scene_from_config


class SyntheticSource:
    def __init__(
        self,
        scene: Scene,
        camera: SyntheticD435,
        fps: float,
        record_to: str | Path | None = None,
        t_believed_true: np.ndarray | None = None,
    ) -> None:
        self.scene = scene
        # T_cam(believed)_cam(true) = M_believed⁻¹ · M_true: the mount error, right-multiplied
        self.t_believed_true = np.eye(4) if t_believed_true is None else t_believed_true
        self.camera = camera
        self.period_s = 1.0 / fps
        self.fps = fps
        self.record_to = record_to
        self._device: SoftwareDepthCamera | None = None
        self._offset_s = 0.0
        self._next_s = 0.0

    def start(self) -> None:
        self._device = SoftwareDepthCamera(
            self.camera.intrinsics,
            self.camera.depth_units_m,
            fps=round(self.fps),
            record_to=self.record_to,
        )
        self._offset_s = wall_minus_monotonic_s()
        self._next_s = time.monotonic()

    @property
    def finished(self) -> bool:
        return False

    def next_frame(self, camera_pose: PoseGetter) -> DepthFrame | None:
        if self._device is None:
            raise RuntimeError("synthetic camera not started")
        # Pace like a camera: one frame per period, never a burst to catch up.
        now = time.monotonic()
        if now < self._next_s:
            time.sleep(self._next_s - now)
        self._next_s = max(self._next_s + self.period_s, time.monotonic())
        pose = camera_pose()
        if pose is None:
            return None  # no pose to render from yet
        return self.render(pose)

    def render(self, camera_pose: CameraPose) -> DepthFrame:
        """One frame from ``camera_pose`` through the software device, unpaced."""
        if self._device is None:
            raise RuntimeError("synthetic camera not started")
        t_base_cam = camera_pose.t_base_cam @ self.t_believed_true
        synthetic = self.camera.render(self.scene, t_base_cam)
        stamp_ms = (camera_pose.time_s + self._offset_s) * 1000.0
        rs_frame = self._device.push(synthetic.depth, stamp_ms, synthetic.frame_number)
        frame = depth_frame_to_array(rs_frame, wall_offset_s=self._offset_s)
        # The stamp's round trip (a double in ms, ~1e12) is good to a fraction of a µs; the pose
        # time itself is the exact capture time.
        return replace(frame, capture_time_s=camera_pose.time_s)

    def stop(self) -> None:
        if self._device is not None:
            self._device.close()
            self._device = None


@dataclass(frozen=True)
class SyntheticSourceFactory:
    """Builds the ``[vision.synthetic]`` scene and camera (in the worker process)."""

    vision: VisionConfig
    believed_mount: PoseConfig = field(default_factory=PoseConfig)  # the worker's [camera.mount]

    def __call__(self) -> SyntheticSource:
        syn = self.vision.synthetic
        camera = SyntheticD435(
            intrinsics=nominal_d435(self.vision.width, self.vision.height),
            artifacts=artifacts_from_config(syn),
            seed=syn.seed,
        )
        return SyntheticSource(
            scene_from_config(syn),
            camera,
            self.vision.fps,
            t_believed_true=mount_error(self.believed_mount, syn.mount),
        )


def mount_error(believed: PoseConfig, true: PoseConfig | None) -> np.ndarray:
    """T_cam(believed)_cam(true): identity when the true mount is not given (None)."""
    if true is None:
        return np.eye(4)
    return invert(believed.matrix()) @ true.matrix()
