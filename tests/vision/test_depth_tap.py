"""The depth tap across a real process boundary: the spawned writer's copy, read here."""

import multiprocessing as mp

import numpy as np

from fvs_rsi.pose import make_transform
from fvs_rsi.vision.depth_tap import STRIDE, DepthTap
from fvs_rsi.vision.frames import DepthFrame
from fvs_rsi.vision.intrinsics import nominal_d435


def _frame(t_s: float) -> DepthFrame:
    depth = (np.arange(480 * 848, dtype=np.uint32).reshape(480, 848) % 5000).astype(np.uint16)
    return DepthFrame(depth, 1e-3, nominal_d435(), 1, t_s * 1e3, t_s)


def _write(tap: DepthTap) -> None:
    hole = make_transform(np.eye(3), (0.1, -0.05, 0.8))
    for k in range(30):  # 30 fps for one second, at 10 Hz: every third frame is kept
        tap.offer(_frame(100.0 + k / 30.0), hole if k < 27 else None, 0.02)


def test_the_worker_hands_out_a_subsampled_millimetre_copy_at_its_rate() -> None:
    tap = DepthTap(10.0)
    assert tap.latest() is None
    proc = mp.get_context("spawn").Process(target=_write, args=(tap,))
    proc.start()
    proc.join(60)
    assert proc.exitcode == 0
    got = tap.latest()
    assert got is not None
    assert got.seq == 10  # 30 frames at 30 fps thinned to 10 Hz
    assert got.capture_time_s == 100.0 + 27 / 30.0
    np.testing.assert_array_equal(got.depth_mm, _frame(0.0).depth[::STRIDE, ::STRIDE])
    k = nominal_d435()
    assert (got.intrinsics.width, got.intrinsics.height) == (848 // STRIDE, 480 // STRIDE)
    assert got.intrinsics.fx == k.fx / STRIDE
    assert got.rim_px is None  # nothing found in the last kept frame


def test_the_rim_is_the_hole_projected_into_the_subsampled_image() -> None:
    tap = DepthTap(10.0)
    tap.offer(_frame(1.0), make_transform(np.eye(3), (0.1, -0.05, 0.8)), 0.02)
    got = tap.latest()
    assert got is not None and got.rim_px is not None
    k = got.intrinsics
    u, v, r = got.rim_px
    assert abs(u - (k.fx * 0.1 / 0.8 + k.ppx)) < 1e-9
    assert abs(v - (k.fy * -0.05 / 0.8 + k.ppy)) < 1e-9
    assert abs(r - k.fx * 0.02 / 0.8) < 1e-9


def test_depth_in_other_units_is_converted_to_millimetres() -> None:
    tap = DepthTap(10.0)
    frame = _frame(1.0)
    tap.offer(DepthFrame(frame.depth // 10, 1e-2, frame.intrinsics, 1, 0.0, 1.0), None, None)
    got = tap.latest()
    assert got is not None
    np.testing.assert_array_equal(got.depth_mm, (frame.depth // 10)[::STRIDE, ::STRIDE] * 10)
