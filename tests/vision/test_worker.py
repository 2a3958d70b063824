"""The worker process: start, observations from the synthetic camera, crash, restart, stop."""

import os
import signal
import time
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np
import pytest

from fvs_rsi.config import PoseConfig, VisionConfig
from fvs_rsi.pose import angle_between_deg, invert, make_transform, pose_to_matrix
from fvs_rsi.vision.worker import VisionWorker, pose_at
from sim.synthetic_camera import SyntheticSourceFactory
from tests.helpers import survivors_of_a_killed_parent, tell_pids

# Camera looking along base +x (the default [vision.synthetic] hole is at x = 2.4 m, z = 1.1 m,
# axis +x), image down = base −z; mounted on the flange with the optical axis along tool x.
R_BASE_CAM = np.column_stack(([0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]))
MOUNT = PoseConfig(x=0.05, b=90.0)


class FailingFactory:
    """A camera that breaks at once (as a missing device would)."""

    def __call__(self):
        raise RuntimeError("no RealSense device connected")


class _StuckSource:
    """A camera whose read never comes back (a USB device hung in the driver's call)."""

    def __init__(self, inside: Path) -> None:
        self.inside = inside

    def start(self) -> None:
        pass

    def next_frame(self, camera_pose):
        self.inside.write_text("reading")
        time.sleep(600.0)

    @property
    def finished(self) -> bool:
        return False

    def stop(self) -> None:
        pass


class StuckFactory:
    def __init__(self, inside: Path) -> None:
        self.inside = inside

    def __call__(self) -> _StuckSource:
        return _StuckSource(self.inside)


def tcp_for_camera(worker: VisionWorker, cam_pos: tuple[float, float, float]) -> np.ndarray:
    return make_transform(R_BASE_CAM, cam_pos) @ invert(worker.t_tcp_cam)


PUBLISHED: set[float] = set()  # every TCP pose time published to a worker in these tests


def run_for(worker: VisionWorker, t_base_tcp: np.ndarray, seconds: float) -> tuple[list, set]:
    got, published = [], PUBLISHED
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        now = time.monotonic()
        worker.publish_tcp_pose(now, t_base_tcp)
        published.add(now)
        obs = worker.poll()
        if obs is not None:
            got.append((time.monotonic(), obs))
        time.sleep(0.004)
    return got, published


def wait_for(predicate, timeout_s: float = 10.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.02)
    return False


def test_synthetic_worker_observes_the_hole_and_survives_a_kill():
    vision = VisionConfig(source="synthetic", fps=30)
    worker = VisionWorker(vision, MOUNT, source_factory=SyntheticSourceFactory(vision))
    try:
        assert worker.poll() is None and not worker.alive
        worker.start()
        assert worker.alive
        t_tcp = tcp_for_camera(worker, (1.8, 0.05, 1.12))  # hole 0.6 m ahead, a bit off-axis
        assert wait_for(lambda: run_for(worker, t_tcp, 0.1)[0] != [], 20.0)
        got, published = run_for(worker, t_tcp, 1.5)
        assert 25 <= len(got) <= 60  # 30 fps for 1.5 s
        seqs = [o.seq for _, o in got]
        assert seqs == sorted(set(seqs))  # each observation once, in order
        # Now and then a random invalid patch covers the rim, or the realistic artifacts make
        # a find doubtful (quality under [vision] min_quality): the service does not use those.
        used = [o for _, o in got if o.found and o.quality >= vision.min_quality]
        assert len(used) >= 0.9 * len(got)
        for polled_at, obs in got:
            assert obs.capture_time_s in published  # rendered from a published TCP pose
            assert 0.0 < polled_at - obs.capture_time_s < 0.5
            if not obs.found:
                assert obs.t_cam_hole is None and obs.quality == 0.0
                continue
            if obs.quality < vision.min_quality:
                continue
            # Truth: hole at base (2.4, 0, 1.1), camera at (1.8, 0.05, 1.12): in the camera
            # frame x = −Δy_base, y = −Δz_base, z = Δx_base.
            np.testing.assert_allclose(obs.t_cam_hole[:3, 3], [0.05, 0.02, 0.6], atol=2e-3)
            assert angle_between_deg(obs.t_cam_hole[:3, 2], [0, 0, 1]) < 1.0
            # x axis = base −Z seen from the camera = image down.
            assert angle_between_deg(obs.t_cam_hole[:3, 0], [0, 1, 0]) < 1.0
        assert worker.error is None

        os.kill(worker.pid, signal.SIGKILL)
        assert wait_for(lambda: not worker.alive, 5.0)
        last_seq = max(seqs)
        restarted_at = time.monotonic()
        worker.restart()
        assert worker.alive
        fresh: list = []

        def fresh_observation() -> bool:
            fresh.extend(o for _, o in run_for(worker, t_tcp, 0.1)[0])
            return any(o.capture_time_s > restarted_at for o in fresh)

        assert wait_for(fresh_observation, 20.0), (worker.alive, worker.error)
        assert all(o.seq > last_seq for o in fresh)  # the count goes on across restarts
    finally:
        worker.stop()
    assert not worker.alive


def test_a_failing_camera_ends_the_worker_with_its_error():
    worker = VisionWorker(VisionConfig(), MOUNT, source_factory=FailingFactory())
    worker.start()
    try:
        assert wait_for(lambda: not worker.alive, 20.0)
        assert "no RealSense device connected" in worker.error
        assert worker.poll() is None
    finally:
        worker.stop(timeout_s=0.5)


def test_synthetic_source_needs_the_sim_factory():
    with pytest.raises(ValueError, match="SyntheticSourceFactory"):
        VisionWorker(VisionConfig(source="synthetic"), MOUNT)


def test_pose_at_interpolates_and_refuses_stale_poses():
    p0 = pose_to_matrix(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    p1 = pose_to_matrix(0.1, 0.0, 0.0, 10.0, 0.0, 0.0)
    samples = [(1.0, p0), (1.1, p1)]
    mid = pose_at(samples, 1.05)
    assert mid[0, 3] == pytest.approx(0.05)
    np.testing.assert_allclose(mid[:3, :3], pose_to_matrix(0, 0, 0, 5.0, 0, 0)[:3, :3], atol=1e-12)
    assert pose_at(samples, 1.15) is p1  # just after the newest: the newest
    assert pose_at(samples, 1.5) is None  # too far from any sample
    assert pose_at([], 1.0) is None


@pytest.mark.parametrize(
    ("policy", "nice", "session", "wanted", "wanted_nice"),
    [
        ("idle", 5, "service", os.SCHED_IDLE, 19),
        ("batch", 19, "own", os.SCHED_BATCH, 19),
        ("other", 7, "own", os.SCHED_OTHER, 7),
    ],
)
def test_the_worker_runs_below_the_service_on_the_other_cores(
    policy: str, nice: int, session: str, wanted: int, wanted_nice: int
) -> None:
    vision = VisionConfig(
        source="synthetic",
        fps=30,
        worker_policy=policy,
        worker_nice=nice,
        worker_session=session,
    )
    service_cpus = sorted(os.sched_getaffinity(0))[:1]
    worker = VisionWorker(
        vision, MOUNT, source_factory=SyntheticSourceFactory(vision), service_cpus=service_cpus
    )
    worker.start()
    try:
        pid = worker.pid
        assert pid is not None

        # Set at the top of the worker's main, before the camera starts: a frame comes after.
        def placed() -> bool:
            return (os.sched_getscheduler(pid), os.getpriority(os.PRIO_PROCESS, pid)) == (
                wanted,
                wanted_nice,  # SCHED_IDLE: always at 19
            )

        assert wait_for(placed), (os.sched_getscheduler(pid), os.getpriority(os.PRIO_PROCESS, pid))
        others = sorted(set(os.sched_getaffinity(0)) - set(service_cpus))
        if others:  # 2 or more cores: none of the service's
            assert sorted(os.sched_getaffinity(pid)) == others
        # "own": a session of its own (its own autogroup: a program's share of its core).
        assert (os.getsid(pid) == pid) == (session == "own")
        assert (os.getsid(pid) == os.getsid(0)) == (session == "service")
        assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the service itself is untouched
    finally:
        worker.stop()


def _service_with_a_stuck_camera(conn: Connection, inside: Path) -> None:
    worker = VisionWorker(VisionConfig(), MOUNT, source_factory=StuckFactory(inside))
    worker.start()  # from this process's main thread: the one the kernel watches
    assert wait_for(inside.exists, 60.0)
    tell_pids(conn, [worker.pid])


def test_a_worker_stuck_in_its_camera_ends_with_the_killed_service(tmp_path: Path) -> None:
    # Its loop's parent.is_alive() check is never reached: only the kernel can end it.
    survivors = survivors_of_a_killed_parent(_service_with_a_stuck_camera, tmp_path / "inside")
    assert survivors == set()
