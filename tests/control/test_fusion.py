import numpy as np
import pytest

from fvs_rsi.control.fusion import Fusion, PoseHistory
from fvs_rsi.pose import invert, pose_to_matrix, rotation_angle_deg

MOUNT = pose_to_matrix(0.08, 0.0, 0.0, 0.0, 90.0, 0.0)
HOLE_IN_BASE = pose_to_matrix(2.4, 0.0, 1.1, 0.0, 90.0, 0.0)


def tcp_at(t_s: float) -> np.ndarray:
    """A TCP moving 50 mm/s along base X while turning 10°/s about base Z."""
    return pose_to_matrix(1.4 + 0.05 * t_s, 0.0, 1.2, 10.0 * t_s, 0.0, 0.0)


def seen_from(t_base_tcp: np.ndarray) -> np.ndarray:
    return invert(t_base_tcp @ MOUNT) @ HOLE_IN_BASE


def make(mode: str = "base") -> Fusion:
    return Fusion(mode, MOUNT, max_age_s=0.2, min_quality=0.5, max_jump_m=0.02, max_jump_deg=3.0)


def test_history_interpolates_between_samples() -> None:
    h = PoseHistory()
    for k in range(10):
        h.add(k * 0.004, tcp_at(k * 0.004))
    mid = h.at(0.006, 0.012)
    assert mid is not None
    assert np.allclose(mid, tcp_at(0.006), atol=1e-9)
    assert h.at(0.5, 0.012) is None  # far beyond the newest sample
    assert h.at(0.036 + 0.01, 0.012) is not None  # just past it: the newest sample


def test_base_fusion_tracks_the_robot_between_camera_frames() -> None:
    f = make("base")
    for k in range(20):
        f.history.add(k * 0.004, tcp_at(k * 0.004))
    # A frame captured at t = 0.02 s, seen 50 ms later than it was taken.
    assert f.on_observation(0.02, True, seen_from(tcp_at(0.02)), 0.9) == "accepted"
    now = 0.076
    fused = f.current(now, tcp_at(now))
    assert fused.doubt is None
    assert np.allclose(fused.t_cam_hole, seen_from(tcp_at(now)), atol=1e-9)
    # The camera-relative mode uses the old frame as it is: an error of the camera's motion.
    c = make("camera")
    c.on_observation(0.02, True, seen_from(tcp_at(0.02)), 0.9)
    stale = c.current(now, tcp_at(now)).t_cam_hole
    assert np.linalg.norm(stale[:3, 3] - seen_from(tcp_at(now))[:3, 3]) > 1e-3


def test_old_pose_is_doubtful_and_says_why() -> None:
    f = make("base")
    f.history.add(0.0, tcp_at(0.0))
    f.on_observation(0.0, True, seen_from(tcp_at(0.0)), 0.9)
    assert f.current(0.1, tcp_at(0.0)).doubt is None
    f.on_observation(0.15, True, seen_from(tcp_at(0.0)), 0.1)  # low quality: not used
    fused = f.current(0.25, tcp_at(0.0))
    assert fused.doubt is not None and "old" in fused.doubt and "low_quality" in fused.doubt


@pytest.mark.parametrize(
    ("found", "quality", "expected"),
    [(False, 0.9, "not_found"), (True, 0.2, "low_quality"), (True, float("nan"), "low_quality")],
)
def test_unusable_observations_are_counted(found: bool, quality: float, expected: str) -> None:
    f = make("base")
    f.history.add(0.0, tcp_at(0.0))
    assert f.on_observation(0.0, found, seen_from(tcp_at(0.0)), quality) == expected
    assert f.counts[expected] == 1
    assert f.current(0.0, tcp_at(0.0)).t_cam_hole is None


def test_capture_time_outside_the_history_is_refused() -> None:
    f = make("base")
    f.history.add(1.0, tcp_at(1.0))
    assert f.on_observation(0.5, True, seen_from(tcp_at(0.5)), 0.9) == "no_tcp_pose"


def test_a_single_jump_is_an_outlier_but_confirmed_jumps_are_accepted() -> None:
    f = make("base")
    f.history.add(0.0, tcp_at(0.0))
    good = seen_from(tcp_at(0.0))
    assert f.on_observation(0.0, True, good, 0.9) == "accepted"
    moved = good.copy()
    moved[0, 3] += 0.05
    assert f.on_observation(0.0, True, moved, 0.9) == "outlier"
    assert f.on_observation(0.0, True, good, 0.9) == "accepted"  # the outlier left no trace
    assert f.on_observation(0.0, True, moved, 0.9) == "outlier"
    assert f.on_observation(0.0, True, moved, 0.9) == "outlier"
    assert f.on_observation(0.0, True, moved, 0.9) == "accepted"  # three frames agree
    est = f.current(0.0, tcp_at(0.0)).t_cam_hole
    assert np.allclose(est, moved, atol=1e-12)
    assert rotation_angle_deg(est[:3, :3].T @ good[:3, :3]) < 1e-9


def _noisy(rng: np.random.Generator, sigma_m: float) -> np.ndarray:
    t = HOLE_IN_BASE.copy()
    t[:3, 3] += rng.normal(0.0, sigma_m, 3)
    return t


def test_base_fusion_averages_frames_of_the_still_hole_and_restarts_on_a_jump() -> None:
    rng = np.random.default_rng(1)
    f = Fusion("base", MOUNT, 0.2, 0.5, 0.02, 3.0, average_frames=10)
    single = make("base")
    f.history.add(0.0, tcp_at(0.0))
    single.history.add(0.0, tcp_at(0.0))
    tcp = tcp_at(0.0)
    avg_err, one_err = [], []
    for _ in range(200):
        obs = invert(tcp @ MOUNT) @ _noisy(rng, 0.0005)
        f.on_observation(0.0, True, obs, 0.9)
        single.on_observation(0.0, True, obs, 0.9)
        est = tcp @ MOUNT @ f.current(0.0, tcp).t_cam_hole
        avg_err.append(np.linalg.norm(est[:3, 3] - HOLE_IN_BASE[:3, 3]))
        one = tcp @ MOUNT @ single.current(0.0, tcp).t_cam_hole
        one_err.append(np.linalg.norm(one[:3, 3] - HOLE_IN_BASE[:3, 3]))
    # Once full, the mean weighs each new frame 1/10 (exponentially): the noise's RMS falls to
    # sqrt(0.1/1.9), about 0.23 of a single frame's.
    assert np.sqrt(np.mean(np.square(avg_err[20:]))) < 0.45 * np.sqrt(np.mean(np.square(one_err)))
    # A hole 5 cm away, confirmed by three frames: the estimate is the new hole at once, not a
    # mean with the old one.
    moved = HOLE_IN_BASE.copy()
    moved[:3, 3] += (0.0, 0.05, 0.0)
    for _ in range(3):
        f.on_observation(0.0, True, invert(tcp @ MOUNT) @ moved, 0.9)
    est = tcp @ MOUNT @ f.current(0.0, tcp).t_cam_hole
    assert np.allclose(est, moved, atol=1e-9)


def test_camera_fusion_is_not_averaged() -> None:
    c = Fusion("camera", MOUNT, 0.2, 0.5, 0.02, 3.0, average_frames=10)
    first, second = seen_from(tcp_at(0.0)), seen_from(tcp_at(0.01))
    c.on_observation(0.0, True, first, 0.9)
    c.on_observation(0.01, True, second, 0.9)
    assert np.array_equal(c.current(0.01, tcp_at(0.01)).t_cam_hole, second)


def test_history_of_floats_is_the_history_of_matrices() -> None:
    # The service adds floats (add_pose), tests and the scan add 4x4s: the same poses come out.
    from fvs_rsi import rot3

    floats, matrices = PoseHistory(), PoseHistory()
    for k in range(10):
        t = tcp_at(k * 0.004)
        floats.add_pose(k * 0.004, rot3.of_rows(t.tolist()))
        matrices.add(k * 0.004, t)
    for time_s in (-0.01, -0.002, 0.0, 0.006, 0.0171, 0.036, 0.04, 0.06):
        a, b = floats.at(time_s, 0.012), matrices.at(time_s, 0.012)
        assert (a is None) == (b is None)
        if a is not None:
            assert np.array_equal(a, b)
            assert np.allclose(a, tcp_at(min(max(time_s, 0.0), 0.036)), atol=1e-9)


def test_current_on_floats_is_current_on_the_matrix() -> None:
    from fvs_rsi import rot3

    f = make("base")
    for k in range(20):
        f.history.add(k * 0.004, tcp_at(k * 0.004))
    f.on_observation(0.02, True, seen_from(tcp_at(0.02)), 0.9)
    now = 0.076
    t = tcp_at(now)
    on_floats = f.current(
        now, None, rot3.compose(rot3.of_rows(t.tolist()), rot3.of_rows(MOUNT.tolist()))
    )
    on_matrix = f.current(now, t)
    assert on_floats.cam_hole == on_matrix.cam_hole
    assert np.array_equal(on_floats.t_cam_hole, on_matrix.t_cam_hole)
    # In BASE the hole's pose is the estimate itself, the same object until the next frame.
    assert on_floats.base_hole is on_matrix.base_hole
    assert np.allclose(np.array(rot3.transform_rows(*on_floats.base_hole)), HOLE_IN_BASE)
    assert f.current(now, None, None).doubt == "no TCP pose in this packet"
    assert make("camera").current(now, None, None).cam_hole is None
