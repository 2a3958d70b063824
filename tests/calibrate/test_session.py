"""What the calibration keeps of the scan's attempts: good detections from a still robot."""

from __future__ import annotations

import numpy as np

from fvs_rsi.calibrate.session import STILL_MM, STILL_WINDOW_S, Collector, still
from fvs_rsi.pose import make_transform, pose_to_matrix, rot_z_deg
from fvs_rsi.scan.robot_watch import RobotWatch
from fvs_rsi.vision.observation import HoleObservation

T_CAM_HOLE = pose_to_matrix(0.01, -0.02, 0.6, 0.0, 3.0, -2.0)


def obs(t_s: float, found: bool = True, quality: float = 1.0) -> HoleObservation:
    return HoleObservation(1, t_s, found, None if found else "no_rim", T_CAM_HOLE, 0.02, quality)


def watch_with(poses: list[tuple[float, np.ndarray]]) -> RobotWatch:
    watch = RobotWatch(0.1)
    for t_s, t in poses:
        watch.history.add(t_s, t)
    return watch


def tcp(x_mm: float, a_deg: float = 0.0) -> np.ndarray:
    return make_transform(rot_z_deg(a_deg), (1.5 + x_mm * 1e-3, 0.0, 1.1))


def history(pose_at) -> list[tuple[float, np.ndarray]]:
    return [(10.0 + k * 0.004, pose_at(k)) for k in range(40)]


def test_still_means_less_than_the_thresholds() -> None:
    assert still(tcp(0.0), tcp(STILL_MM * 0.9))
    assert not still(tcp(0.0), tcp(STILL_MM * 1.1))
    assert not still(tcp(0.0), tcp(0.0, a_deg=0.05))
    assert not still(None, tcp(0.0))  # no pose that long ago: not known to be still


def test_a_good_detection_from_a_still_robot_is_kept_with_its_rist() -> None:
    watch = watch_with(history(lambda k: tcp(0.0)))
    keep = Collector(min_quality=0.5)
    assert keep(obs(10.1), watch)  # counts as the pose's attempt
    assert keep.frames == 1 and len(keep.observations) == 1
    o = keep.observations[0]
    assert np.allclose(o.t_base_tcp, tcp(0.0))
    assert np.allclose(o.centre_cam_m, T_CAM_HOLE[:3, 3]) and np.allclose(
        o.axis_cam, T_CAM_HOLE[:3, 2]
    )


def test_moving_robot_missed_or_poor_detections_are_left_out() -> None:
    creeping = watch_with(history(lambda k: tcp(0.02 * k)))  # 5 mm/s
    keep = Collector(min_quality=0.5)
    t_s = 10.0 + STILL_WINDOW_S + 0.06
    assert not keep(obs(t_s), creeping)  # not an attempt: the scan waits for a frame at rest
    assert keep.moving == 1
    still_watch = watch_with(history(lambda k: tcp(0.0)))
    assert keep(obs(t_s, found=False), still_watch)  # a miss at rest is an attempt
    assert keep(obs(t_s, quality=0.4), still_watch)
    keep(obs(99.0), still_watch)  # captured outside the RIst history
    assert keep.frames == 4 and keep.observations == [] and keep.moving == 1
