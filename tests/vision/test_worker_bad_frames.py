"""Frames that do not fit their own description reach the worker: an observation with reason
"bad_frame", never a pose, and the worker goes on (e.g. a recording whose resolution changes
mid-stream, handed on with the old intrinsics)."""

import time
from dataclasses import dataclass

import numpy as np

from fvs_rsi.config import PoseConfig, VisionConfig
from fvs_rsi.vision.detector import BAD_FRAME
from fvs_rsi.vision.frames import DepthFrame
from fvs_rsi.vision.intrinsics import nominal_d435
from fvs_rsi.vision.worker import VisionWorker
from sim.d435 import SyntheticD435
from tests.vision.scenes import wall_ahead


class _Source:
    """Good 848x480 frames, then 640x480 depth still labelled 848x480, then good ones again."""

    def __init__(self) -> None:
        self.k = 0
        self.cam = SyntheticD435(seed=4)
        self.scene = wall_ahead(0.6)

    def start(self) -> None:
        pass

    @property
    def finished(self) -> bool:
        return self.k >= 9

    def next_frame(self, camera_pose) -> DepthFrame | None:
        if self.finished:
            time.sleep(0.01)
            return None
        time.sleep(0.03)
        depth = self.cam.render(self.scene, np.eye(4)).depth
        if 3 <= self.k < 6:
            depth = np.ascontiguousarray(depth[:, :640])  # the stream changed resolution
        self.k += 1
        return DepthFrame(depth, 0.001, nominal_d435(848, 480), self.k, 0.0, time.monotonic())

    def stop(self) -> None:
        pass


@dataclass(frozen=True)
class _Factory:
    def __call__(self) -> _Source:
        return _Source()


def test_bad_frame_is_a_reason_not_a_pose():
    assert not BAD_FRAME.found and BAD_FRAME.reason == "bad_frame"
    assert BAD_FRAME.t_cam_hole is None and BAD_FRAME.score == 0.0


def test_the_worker_reports_bad_frames_and_goes_on():
    worker = VisionWorker(VisionConfig(), PoseConfig(), source_factory=_Factory())
    worker.start()
    got = []
    try:
        end = time.monotonic() + 30.0
        while len(got) < 9 and time.monotonic() < end:
            obs = worker.poll()
            if obs is not None:
                got.append(obs)
            time.sleep(0.002)
        assert worker.alive and worker.error is None
    finally:
        worker.stop()
    bad = [o for o in got if o.reason == "bad_frame"]
    assert bad and all(not o.found and o.t_cam_hole is None for o in bad)
    assert any(o.found for o in got[got.index(bad[-1]) :])  # good frames after them are found
