"""A recording made at test time, played back through the worker (source = "playback")."""

import time

import numpy as np

from fvs_rsi.config import PoseConfig, VisionConfig
from fvs_rsi.vision.frames import wall_minus_monotonic_s
from fvs_rsi.vision.software_device import SoftwareDepthCamera
from fvs_rsi.vision.worker import VisionWorker
from sim.d435 import SyntheticD435
from sim.scene import Hole
from tests.vision.scenes import wall_ahead


def test_worker_plays_back_a_recording(tmp_path):
    path = tmp_path / "hole.db3"
    cam = SyntheticD435(seed=2)
    offset = wall_minus_monotonic_s()
    with SoftwareDepthCamera(cam.intrinsics, record_to=path) as dev:
        for k in range(5):
            depth = cam.render(wall_ahead(0.6, holes=(Hole(0.01 * k, 0.0, 0.02),)), np.eye(4)).depth
            dev.push(depth, (time.monotonic() + offset) * 1000.0, k)
    vision = VisionConfig(source="playback", playback_file=path, playback_real_time=False)
    worker = VisionWorker(vision, PoseConfig())
    worker.start()
    got = []
    try:
        end = time.monotonic() + 20.0
        while len(got) < 5 and time.monotonic() < end:
            obs = worker.poll()
            if obs is not None:
                got.append(obs)
            time.sleep(0.002)
        assert worker.alive  # a finished recording idles, it does not crash the worker
    finally:
        worker.stop()
    assert len(got) >= 3  # the newest value is kept, a fast writer may pass some by
    assert all(o.found for o in got)
    # What the service would use (the realistic artifacts make some finds doubtful).
    used = [o for o in got if o.quality >= vision.min_quality]
    assert len(used) >= 3
    xs = [o.t_cam_hole[0, 3] for o in used]
    assert xs == sorted(xs)
    last = max(used, key=lambda o: o.seq)
    k = round(last.t_cam_hole[0, 3] / 0.01)  # the frame it came from: hole at 0.01·k m
    assert 0 <= k <= 4 and abs(last.t_cam_hole[0, 3] - 0.01 * k) < 1.5e-3
