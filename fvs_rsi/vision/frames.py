"""From a pyrealsense2 depth frame to plain arrays: the one path every frame source shares.

Live camera, recorded playback and the software device all hand their rs.depth_frame here, so
the intrinsics (from the frame's own stream profile), the depth units (from the sensor, via
``get_units``) and the timestamps are read the same way whatever produced the frame.

Timestamps. librealsense stamps a frame in milliseconds; in the ``system_time`` and
``global_time`` domains that is the host's wall clock (time.time()) at capture, in
``hardware_clock`` the camera's own clock. The service works on the host's monotonic clock, so a
wall-clock stamp is mapped with the offset wall − monotonic; a hardware stamp cannot be, and the
frame's arrival time stands in for it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pyrealsense2 as rs

from fvs_rsi.vision.intrinsics import Intrinsics

_WALL_CLOCK_DOMAINS = (rs.timestamp_domain.system_time, rs.timestamp_domain.global_time)


@dataclass(frozen=True, slots=True)
class DepthFrame:
    depth: np.ndarray  # (height, width) uint16, owned (not librealsense's buffer)
    depth_units_m: float
    intrinsics: Intrinsics
    frame_number: int
    timestamp_ms: float  # as librealsense stamped it
    capture_time_s: float  # host time.monotonic() of the capture


@dataclass(frozen=True, slots=True)
class CameraPose:
    """Where the camera was (T_base_cam, metres) at host monotonic time ``time_s``."""

    time_s: float
    t_base_cam: np.ndarray


PoseGetter = Callable[[], CameraPose | None]


class FrameSource(Protocol):
    """What the vision worker reads frames from."""

    def start(self) -> None: ...

    def next_frame(self, camera_pose: PoseGetter) -> DepthFrame | None:
        """The next frame, or None if none came in time (or the recording has ended).
        ``camera_pose()`` gives the newest camera pose from the service's TCP poses (only a
        synthetic camera calls it: it renders from there, at the moment it renders)."""
        ...

    @property
    def finished(self) -> bool:
        """A recording played to its end: no frame will come any more."""
        ...

    def stop(self) -> None: ...


def wall_minus_monotonic_s() -> float:
    return time.time() - time.monotonic()


def intrinsics_from_rs(intr: rs.intrinsics) -> Intrinsics:
    return Intrinsics(
        width=int(intr.width),
        height=int(intr.height),
        fx=float(intr.fx),
        fy=float(intr.fy),
        ppx=float(intr.ppx),
        ppy=float(intr.ppy),
    )


def depth_frame_to_array(
    frame: rs.depth_frame, wall_offset_s: float | None = None, arrival_s: float | None = None
) -> DepthFrame:
    """Copy one depth frame out of librealsense.

    ``wall_offset_s``: wall − monotonic clock offset to map a wall-clock stamp (default: now);
    ``arrival_s``: the monotonic time the frame arrived, used for hardware-clock stamps and when
    a recording's old stamps mean nothing now (default: now).
    """
    if frame.get_profile().format() != rs.format.z16:
        raise ValueError(f"expected a Z16 depth frame, got {frame.get_profile().format()}")
    depth = np.array(frame.get_data(), dtype=np.uint16, copy=True)
    profile = frame.get_profile().as_video_stream_profile()
    stamp_ms = float(frame.get_timestamp())
    if arrival_s is None:
        arrival_s = time.monotonic()
    if frame.get_frame_timestamp_domain() in _WALL_CLOCK_DOMAINS:
        offset = wall_minus_monotonic_s() if wall_offset_s is None else wall_offset_s
        capture_s = stamp_ms / 1000.0 - offset
    else:
        capture_s = arrival_s
    return DepthFrame(
        depth=depth,
        depth_units_m=float(frame.get_units()),
        intrinsics=intrinsics_from_rs(profile.get_intrinsics()),
        frame_number=int(frame.get_frame_number()),
        timestamp_ms=stamp_ms,
        capture_time_s=capture_s,
    )
