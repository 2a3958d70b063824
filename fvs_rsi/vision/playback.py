"""Recorded depth: .db3 (what pyrealsense2 >= 2.58 records) and .bag, through a pipeline.

rs.config.enable_device_from_file(path, repeat_playback=False) plays the file once; with
set_real_time(False) librealsense delivers frame after frame as fast as they are read (no frame
dropped), with True at the recorded pace. The recorded stamps belong to the past, so a frame's
capture time here is its arrival on the host's monotonic clock.
"""

from __future__ import annotations

import time
from pathlib import Path

import pyrealsense2 as rs

from fvs_rsi.files import MAX_RECORDING_BYTES, check_regular
from fvs_rsi.vision.frames import DepthFrame, PoseGetter, depth_frame_to_array

RECORDING_SUFFIXES = (".db3", ".bag")
_WAIT_MS = 100  # short, so the end of a recording is noticed soon


class PlaybackSource:
    def __init__(self, path: str | Path, real_time: bool = True) -> None:
        self.path = Path(path)
        self.real_time = real_time
        self._pipeline: rs.pipeline | None = None
        self._playback: rs.playback | None = None
        self._finished = False

    def start(self) -> None:
        # Regular and bounded before librealsense opens it (a FIFO would block it forever).
        check_regular(self.path, MAX_RECORDING_BYTES)
        if self.path.suffix.lower() not in RECORDING_SUFFIXES:
            raise ValueError(f"{self.path}: not a .db3 or .bag recording")
        config = rs.config()
        config.enable_device_from_file(str(self.path), repeat_playback=False)
        config.enable_stream(rs.stream.depth)
        pipeline = rs.pipeline()
        try:
            profile = pipeline.start(config)
        except RuntimeError as exc:
            raise ValueError(f"{self.path}: cannot play back a depth stream: {exc}") from None
        self._playback = profile.get_device().as_playback()
        self._playback.set_real_time(self.real_time)
        self._pipeline = pipeline
        self._finished = False

    @property
    def finished(self) -> bool:
        return self._finished

    def next_frame(self, camera_pose: PoseGetter | None = None) -> DepthFrame | None:
        if self._pipeline is None or self._finished:
            return None
        ok, frames = self._pipeline.try_wait_for_frames(_WAIT_MS)
        if not ok:
            playback = self._playback  # set by start() together with the pipeline
            if playback is not None and playback.current_status() == rs.playback_status.stopped:
                self._finished = True
            return None
        depth = frames.get_depth_frame()
        if not depth:
            return None
        return depth_frame_to_array(depth, arrival_s=time.monotonic(), wall_offset_s=None)

    def stop(self) -> None:
        if self._pipeline is not None:
            self._pipeline.stop()
            self._pipeline = None
            self._playback = None


def read_recorded_frame(path: str | Path, index: int = 0) -> DepthFrame:
    """Frame ``index`` (0 = first) of a recording, read as fast as possible."""
    if index < 0:
        raise ValueError("frame index must be >= 0")
    source = PlaybackSource(path, real_time=False)
    source.start()
    try:
        seen = 0
        while True:
            frame = source.next_frame()
            if frame is None:
                if source.finished:
                    raise ValueError(f"{path}: has {seen} depth frame(s), no frame {index}")
                continue
            if seen == index:
                return frame
            seen += 1
    finally:
        source.stop()
