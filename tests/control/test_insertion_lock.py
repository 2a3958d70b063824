"""The hole lock (control/insertion_lock.py), pure: it locks the mean of the standoff's frames once
the mean's standard error is within its bound, on the real fusion's running mean of realistic
D435 frames where every-frame agreement waits; never on two holes, an outlier or a drift; keeps
its lock once taken, and starts over when cleared."""

from __future__ import annotations

import numpy as np
import pytest

from fvs_rsi.config import SyntheticVisionConfig, TargetConfig
from fvs_rsi.control.features import desired_transform
from fvs_rsi.control.fusion import Fusion
from fvs_rsi.control.insertion_lock import HoleLock, mean_pose
from fvs_rsi.pose import invert, make_transform, rot_x_deg, rot_y_deg
from fvs_rsi.vision.detector import detect_hole
from sim.d435 import SyntheticD435, artifacts_from_config
from sim.scene import single_hole_scene

HOLE = make_transform(rot_y_deg(8.0) @ rot_x_deg(27.0), (1.2, 0.1, 0.9))
# The defaults of [insertion] and [vision] average_frames.
DEFAULTS = {"min_frames": 10, "max_frames": 40, "error_mm": 0.15, "error_deg": 0.05}
CAPS = {"outlier_mm": 2.0, "outlier_deg": 0.2}


def _lock(smoothing_frames: int = 3, **changes: float) -> HoleLock:
    args = {**DEFAULTS, **CAPS, **changes}
    return HoleLock(
        int(args["min_frames"]), int(args["max_frames"]), args["error_mm"], args["error_deg"],
        args["outlier_mm"], args["outlier_deg"], smoothing_frames,
    )  # fmt: skip


def _seen(dx_mm: float = 0.0, dy_mm: float = 0.0, tilt_deg: float = 0.0) -> np.ndarray:
    """HOLE seen dx, dy across its axis (its own x, y) and tilted about its x."""
    return HOLE @ make_transform(rot_x_deg(tilt_deg), (dx_mm * 1e-3, dy_mm * 1e-3, 0.0))


def _across_mm(t: np.ndarray) -> float:
    d = HOLE[:3, :3].T @ (t[:3, 3] - HOLE[:3, 3])
    return float(np.hypot(d[0], d[1])) * 1e3


def _fused(frames: list[np.ndarray], average_frames: int = 3) -> list[np.ndarray]:
    """The frames through the service's own fusion ("base", the camera at BASE), as the hook
    sees them: its running mean after each accepted frame."""
    fusion = Fusion("base", np.eye(4), 1.0, 0.5, 0.02, 3.0, average_frames=average_frames)
    out = []
    for k, frame in enumerate(frames):
        t_s = 0.033 * k
        fusion.history.add(t_s, np.eye(4))
        assert fusion.on_observation(t_s, True, frame, 1.0) == "accepted"
        fused = fusion.current(t_s, np.eye(4)).t_cam_hole
        assert fused is not None
        out.append(fused)
    return out


def _first_lock(lock: HoleLock, estimates: list[np.ndarray]) -> int | None:
    """The number of estimates fed before the lock came (None: never)."""
    for k, t in enumerate(estimates):
        if lock.add(t) is not None:
            return k + 1
    return None


def _old_lock_frames(estimates: list[np.ndarray], frames: int = 10) -> int | None:
    """main's criterion: every one of ``frames`` estimates within aligned_mm (0.5) across the
    axis of their mean and aligned_deg (0.2) of its axis."""
    for k in range(frames, len(estimates) + 1):
        window = estimates[k - frames : k]
        mean = mean_pose(window)
        axis = mean[:3, 2]
        ok = True
        for t in window:
            d = t[:3, 3] - mean[:3, 3]
            across = np.linalg.norm(d - (d @ axis) * axis)
            ok &= across <= 0.5e-3 and t[:3, 2] @ axis >= np.cos(np.radians(0.2))
        if ok:
            return k
    return None


def _d435_frames(count: int, seed: int, standoff_m: float) -> list[np.ndarray]:
    """The realistic synthetic D435 (its default artifacts) ``standoff_m`` from the hole on its
    axis, 0.15 m off it (the paper's 0, 0.15, 0.6 m at [insertion]'s default standoff), the
    detector's estimates moved into BASE."""
    syn = SyntheticVisionConfig()
    scene = single_hole_scene(HOLE, syn.hole_radius)
    camera = SyntheticD435(artifacts=artifacts_from_config(syn), seed=seed)
    t_base_cam = HOLE @ invert(desired_transform(TargetConfig(x=0.0, y=0.15, z=standoff_m)))
    reference = t_base_cam[:3, :3].T @ np.array([0.0, 0.0, -1.0])
    out: list[np.ndarray] = []
    previous = None
    while len(out) < count:
        frame = camera.render(scene, t_base_cam)
        det = detect_hole(
            frame.depth, frame.intrinsics, reference, depth_units_m=frame.depth_units_m,
            previous=previous,
        )  # fmt: skip
        if det.found and det.t_cam_hole is not None:
            previous = det.t_cam_hole
            out.append(t_base_cam @ det.t_cam_hole)
    return out


def test_the_running_mean_is_undone_exactly() -> None:
    # Frames through the real fusion (average_frames 3): the window holds the frames themselves
    # again, so it scatters by theirs (0.3 mm), not by the running mean's much smaller swing,
    # and locks on exactly their mean. Its first three estimates (the fusion's mean still
    # filling) are left out; the next only starts the undoing.
    frames = [_seen(0.3 if k % 2 else -0.3, 0.0, 0.01 * (k % 3)) for k in range(40)]
    fused = _fused(frames)[2:]
    used = frames[3:]
    across = np.array([[(HOLE[:3, :3].T @ (t[:3, 3] - HOLE[:3, 3]))[0]] for t in used])
    se_mm = float(np.std(across, ddof=1)) / np.sqrt(len(used)) * 1e3
    window = {"min_frames": len(used), "max_frames": len(used)}
    assert _first_lock(_lock(error_mm=0.99 * se_mm, **window), fused) is None
    lock = _lock(error_mm=1.01 * se_mm, **window)
    assert _first_lock(lock, fused) == len(fused)
    assert lock.locked is not None and np.allclose(lock.locked, mean_pose(used), atol=1e-12)


def test_a_realistic_noisy_window_locks_where_every_frame_agreeing_waits() -> None:
    # 150 frames of the realistic D435 0.9 m from the hole (per-frame scatter across the axis
    # 0.46 / 0.40 mm). With [vision] average_frames = 1 no 10 of them in a row lie within
    # aligned_mm of their mean: main's lock waits through all of them; this one locks within
    # 30, nearer the hole than a single frame. With the running mean of 3 it sees the same
    # frames (undone) and locks on the same frame. At the default 0.6 m standoff the detector's
    # frames now scatter by 0.26 / 0.38 mm (the bore's prior, vision/rim_circle.py) and ten in
    # a row within 0.5 mm come by chance: the old rule locked on 8 of seeds 1-10 there (frames
    # 10-101); at 0.9 m it waited through all 145 on seeds 1-7, this lock took 11-19 frames
    # (45 on seed 1).
    raw = _d435_frames(150, seed=2, standoff_m=0.9)
    plain = _fused(raw, average_frames=1)[5:]
    assert _old_lock_frames(plain) is None
    lock = _lock(smoothing_frames=1)
    n = _first_lock(lock, plain)
    assert n is not None and n <= 30
    assert lock.locked is not None and _across_mm(lock.locked) <= 0.3
    averaged = _lock(smoothing_frames=3)
    assert _first_lock(averaged, _fused(raw, average_frames=3)[5:]) == n
    assert averaged.locked is not None
    assert np.allclose(averaged.locked, lock.locked, atol=1e-9)


@pytest.mark.parametrize("separation_mm", [3.0, 6.0])
def test_two_holes_seen_in_turn_never_lock(separation_mm: float) -> None:
    # Every other frame (and runs of five) sees a second hole beside the first, both with
    # 0.3 mm of noise: the midpoint is half the separation off either hole. (At 2 mm, the
    # outlier cap, the window's scatter is on the edge of what may lock: once in 1200 frames
    # its sample dipped under: docs/insertion.md, "Lock".)
    rng = np.random.default_rng(5)
    for pattern in (lambda k: k % 2, lambda k: (k // 5) % 2):
        frames = [
            _seen(separation_mm * pattern(k) + rng.normal(0, 0.3), rng.normal(0, 0.3))
            for k in range(1200)
        ]
        assert _first_lock(_lock(), _fused(frames)) is None


def test_a_lone_outlier_is_never_averaged_in() -> None:
    # Noise-free frames of the hole, one 2.4 mm off (a flickering detector, under the fusion's
    # max_jump_m): it leaves the window, the lock is the hole itself.
    frames = [_seen(2.4 if k == 6 else 0.0) for k in range(30)]
    lock = _lock()
    assert _first_lock(lock, _fused(frames)) is not None
    assert lock.locked is not None and _across_mm(lock.locked) < 1e-9
    # An axis off by more than the cap is an outlier as well.
    tilted = [_seen(tilt_deg=0.5 if k == 6 else 0.0) for k in range(30)]
    lock = _lock()
    assert _first_lock(lock, _fused(tilted)) is not None
    assert lock.locked is not None and abs(float(lock.locked[:3, 2] @ HOLE[:3, 2]) - 1.0) < 1e-12


def test_a_non_finite_estimate_is_left_out_without_a_crash() -> None:
    # NaN anywhere in an estimate (the sample covariance of NaN is silently 0 to eigvalsh, and
    # the mean's SVD raises): it is an outlier; the lock that follows is the finite hole.
    bad = _seen()
    bad[0, 3] = np.nan
    fused = _fused([_seen()] * 20)
    lock = _lock()
    for t in [*fused[2:5], bad, *fused[2:8], np.full((4, 4), np.inf), *fused[2:20]]:
        lock.add(t)
    assert lock.locked is not None and np.isfinite(lock.locked).all()
    assert _across_mm(lock.locked) < 1e-9


@pytest.mark.parametrize(("drift_mm_s", "noise_mm"), [(5.0, 0.5), (8.0, 0.5), (1.0, 0.05)])
def test_a_drifting_estimate_never_locks(drift_mm_s: float, noise_mm: float) -> None:
    # The estimate creeping sideways (at 30 fps) under the D435's 0.5 mm of noise a frame, or a
    # quiet camera's 0.05 mm, for 30 s: each window's scatter stays small enough, but the line
    # through it slopes, or puts the newest frame more than 2 bounds from the mean; its oldest
    # frames are not dropped as outliers (which would keep the window short and the drift
    # unseen). (Slower drifts under the D435's noise are not told from it in the 11-20 frames
    # a lock takes: docs/insertion.md, "Lock".)
    for seed in range(3):
        rng = np.random.default_rng(seed)
        frames = [
            _seen(drift_mm_s * k / 30 + rng.normal(0, noise_mm), rng.normal(0, noise_mm))
            for k in range(900)
        ]
        assert _first_lock(_lock(), _fused(frames)) is None
        # The same noise at rest locks.
        rest = [_seen(rng.normal(0, noise_mm), rng.normal(0, noise_mm)) for k in range(900)]
        assert _first_lock(_lock(), _fused(rest)) is not None


def test_a_noisier_camera_locks_later_but_locks() -> None:
    # The D435's scatter across the axis (0.25 / 0.57 mm a frame) and 1.5 times it: about 2.25
    # times the frames, each lock within 3 bounds of the hole.
    rng = np.random.default_rng(11)
    counts = []
    for scale in (1.0, 1.5):
        frames = [
            _seen(rng.normal(0, 0.25 * scale), rng.normal(0, 0.57 * scale)) for _ in range(400)
        ]
        lock = _lock()
        counts.append(_first_lock(lock, _fused(frames)))
        assert lock.locked is not None and _across_mm(lock.locked) <= 3 * 0.15
    assert counts[0] is not None and counts[1] is not None and counts[1] > 1.5 * counts[0]


def test_the_lock_stays_and_clear_starts_over() -> None:
    lock = _lock(smoothing_frames=1, min_frames=5)
    assert _first_lock(lock, [_seen()] * 6) == 6
    locked = lock.locked
    # Later frames do not move it (they check it elsewhere), however far off they are.
    assert lock.add(_seen(5.0)) is locked
    lock.clear()
    assert lock.locked is None and lock.add(_seen()) is None and lock.frames == 0


def test_the_depth_along_the_axis_does_not_decide() -> None:
    along = [HOLE @ make_transform(np.eye(3), (0.0, 0.0, 0.002 * (-1) ** k)) for k in range(7)]
    assert _first_lock(_lock(smoothing_frames=1, min_frames=5), along) == 6


def test_mean_pose_of_rotations_either_side_is_the_middle() -> None:
    a, b = _seen(tilt_deg=0.3), _seen(tilt_deg=-0.3)
    assert np.allclose(mean_pose([a, b]), HOLE, atol=1e-12)
