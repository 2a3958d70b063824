import time

import numpy as np
import pytest

from fvs_rsi.vision.frames import depth_frame_to_array, wall_minus_monotonic_s
from fvs_rsi.vision.intrinsics import Intrinsics
from fvs_rsi.vision.playback import PlaybackSource, read_recorded_frame
from fvs_rsi.vision.software_device import SoftwareDepthCamera
from sim.d435 import SyntheticD435
from tests.vision.scenes import wall_ahead

INTR = Intrinsics(848, 480, 424.75, 425.25, 422.5, 241.0)


def frames(n: int) -> list[np.ndarray]:
    cam = SyntheticD435(intrinsics=INTR, seed=1)
    return [cam.render(wall_ahead(0.5 + 0.1 * k), np.eye(4)).depth for k in range(n)]


def test_software_device_round_trip():
    offset = wall_minus_monotonic_s()
    images = frames(3)
    with SoftwareDepthCamera(INTR, depth_units_m=0.001, fps=30) as cam:
        for k, img in enumerate(images):
            t = 100.0 + k / 30
            out = depth_frame_to_array(cam.push(img, (t + offset) * 1000.0, k), offset)
            assert np.array_equal(out.depth, img)
            assert out.depth_units_m == pytest.approx(0.001)
            assert out.frame_number == k
            assert out.capture_time_s == pytest.approx(t, abs=1e-6)
            assert out.intrinsics.width == 848 and out.intrinsics.height == 480
            assert out.intrinsics.fx == pytest.approx(424.75) and out.intrinsics.ppy == 241.0


def test_software_device_rejects_a_wrong_image():
    with SoftwareDepthCamera(INTR) as cam, pytest.raises(ValueError, match="848x480"):
        cam.push(np.zeros((480, 640), np.uint16), 0.0, 0)


def test_record_to_db3_and_play_back(tmp_path):
    path = tmp_path / "synthetic.db3"
    images = frames(4)
    offset = wall_minus_monotonic_s()
    with SoftwareDepthCamera(INTR, depth_units_m=0.0005, record_to=path) as cam:
        for k, img in enumerate(images):
            cam.push(img, (time.monotonic() + offset) * 1000.0, k)
    assert path.stat().st_size > 0
    source = PlaybackSource(path, real_time=False)
    source.start()
    got = []
    while not source.finished:
        frame = source.next_frame()
        if frame is not None:
            got.append(frame)
            time.sleep(0.05)  # a slow reader: nothing may be dropped
    source.stop()
    assert [f.frame_number for f in got] == [0, 1, 2, 3]
    for frame, img in zip(got, images, strict=True):
        assert np.array_equal(frame.depth, img)
        assert frame.depth_units_m == pytest.approx(0.0005)
        assert frame.intrinsics.fx == pytest.approx(424.75)
    third = read_recorded_frame(path, 2)
    assert np.array_equal(third.depth, images[2])
    with pytest.raises(ValueError, match="has 4 depth frame"):
        read_recorded_frame(path, 4)


def test_playback_of_bad_files(tmp_path):
    with pytest.raises(ValueError, match="not found"):
        PlaybackSource(tmp_path / "none.db3").start()
    junk = tmp_path / "junk.db3"
    junk.write_bytes(b"not a recording")
    with pytest.raises(ValueError, match="cannot play back"):
        PlaybackSource(junk).start()
    txt = tmp_path / "depth.txt"
    txt.write_text("x")
    with pytest.raises(ValueError, match=r"not a \.db3 or \.bag"):
        PlaybackSource(txt).start()
