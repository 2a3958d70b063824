"""The hole lock (control/insertion_lock.py), pure: it locks the mean of agreeing frames, waits
out a frame that disagrees, keeps its lock once taken, and starts over when cleared."""

from __future__ import annotations

import numpy as np

from fvs_rsi.control.insertion_lock import HoleLock, mean_pose
from fvs_rsi.pose import make_transform, rot_x_deg, rot_y_deg

HOLE = make_transform(rot_y_deg(8.0) @ rot_x_deg(27.0), (1.2, 0.1, 0.9))


def _seen(dx_mm: float = 0.0, dy_mm: float = 0.0, tilt_deg: float = 0.0) -> np.ndarray:
    """HOLE seen dx, dy across its axis (its own x, y) and tilted about its x."""
    return HOLE @ make_transform(rot_x_deg(tilt_deg), (dx_mm * 1e-3, dy_mm * 1e-3, 0.0))


def _across_mm(t: np.ndarray) -> float:
    d = HOLE[:3, :3].T @ (t[:3, 3] - HOLE[:3, 3])
    return float(np.hypot(d[0], d[1])) * 1e3


def test_agreeing_frames_lock_their_mean() -> None:
    lock = HoleLock(4, 0.5, 0.2)
    frames = [_seen(0.3, 0.0), _seen(-0.3, 0.1), _seen(0.1, -0.2), _seen(-0.1, 0.1, 0.1)]
    for t in frames[:3]:
        assert lock.add(t) is None  # fewer than 4 frames: no lock yet
    locked = lock.add(frames[3])
    assert locked is not None and _across_mm(locked) < 1e-9  # their mean, the true hole
    r = locked[:3, :3]
    assert np.allclose(r.T @ r, np.eye(3)) and np.isclose(np.linalg.det(r), 1.0)
    # Later frames do not move it (they check it elsewhere), however far off they are.
    assert lock.add(_seen(5.0, 0.0)) is locked


def test_a_frame_that_disagrees_holds_the_lock_back_until_it_leaves_the_window() -> None:
    lock = HoleLock(3, 0.5, 0.2)
    assert lock.add(_seen(0.0)) is None
    assert lock.add(_seen(1.6)) is None  # 1.07 mm from the mean of three: not yet
    assert lock.add(_seen(0.0)) is None
    assert lock.add(_seen(0.0)) is None  # the window still holds the 1.6 mm frame
    locked = lock.add(_seen(0.0))
    assert locked is not None and _across_mm(locked) < 1e-9
    # An axis off by more than spread_deg disagrees as well.
    tilted = HoleLock(2, 0.5, 0.2)
    tilted.add(_seen(tilt_deg=0.0))
    assert tilted.add(_seen(tilt_deg=0.5)) is None


def test_the_depth_along_the_axis_does_not_decide() -> None:
    lock = HoleLock(2, 0.5, 0.2)
    lock.add(HOLE @ make_transform(np.eye(3), (0.0, 0.0, 0.002)))
    assert lock.add(HOLE @ make_transform(np.eye(3), (0.0, 0.0, -0.002))) is not None


def test_clear_starts_over() -> None:
    lock = HoleLock(2, 0.5, 0.2)
    lock.add(_seen(0.0))
    lock.add(_seen(0.0))
    assert lock.locked is not None
    lock.clear()
    assert lock.locked is None and lock.add(_seen(0.0)) is None


def test_mean_pose_of_rotations_either_side_is_the_middle() -> None:
    a, b = _seen(tilt_deg=0.3), _seen(tilt_deg=-0.3)
    assert np.allclose(mean_pose([a, b]), HOLE, atol=1e-12)
