"""fvs_rsi.scan.through_rsi.ObservationTap: observations go to the scan, never to the servo.
(The scanner itself runs against the emulator in tests/commands/test_scan.py.)"""

import numpy as np

from fvs_rsi.scan.through_rsi import ObservationTap
from fvs_rsi.vision.observation import HoleObservation


class FakeWorker:
    def __init__(self) -> None:
        self.queue = [HoleObservation(k, 0.1 * k, True, None, np.eye(4), 0.02, 0.9) for k in (1, 2)]
        self.calls: list[str] = []
        self.poses: list[float] = []
        self.alive = True

    def poll(self) -> HoleObservation | None:
        return self.queue.pop(0) if self.queue else None

    def publish_tcp_pose(self, time_s: float, t_base_tcp: np.ndarray) -> None:
        self.poses.append(time_s)

    def start(self) -> None:
        self.calls.append("start")

    def stop(self) -> None:
        self.calls.append("stop")

    def restart(self) -> None:
        self.calls.append("restart")


def test_tap_keeps_observations_for_the_scan_and_passes_poses_on() -> None:
    worker = FakeWorker()
    tap = ObservationTap(worker)
    assert [tap.poll() for _ in range(3)] == [None, None, None]  # the service gets nothing
    assert [obs.seq for obs in tap.take()] == [1, 2]
    assert tap.take() == []
    tap.publish_tcp_pose(1.5, np.eye(4))
    assert worker.poses == [1.5]
    tap.start()
    tap.restart()
    tap.stop()
    assert worker.calls == ["start", "restart", "stop"] and tap.alive
