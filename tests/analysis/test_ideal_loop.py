import numpy as np
import pytest

from fvs_rsi.analysis.ideal_loop import ServoRefused, run_ideal_loop
from fvs_rsi.analysis.trajectory_io import camera_steps
from fvs_rsi.config import load_settings
from fvs_rsi.pose import pose_to_matrix

START = pose_to_matrix(0.11, 0.005, 0.9, 0.0, 8.0, 27.0)


def test_the_camera_moves_exactly_by_the_commanded_step_wherever_the_robot_is() -> None:
    runs = []
    for frame, mount in (
        ("base", {}),
        ("tool", {"x": 0.08, "b": 90.0}),
        ("base", {"z": 0.2, "a": 30.0, "b": -89.9}),
    ):
        settings = load_settings(None, rsi={"correction_frame": frame}, camera={"mount": mount})
        traj = run_ideal_loop(settings, START, 1.0)
        poses = [pose_to_matrix(*row) for row in traj.hole_pose]
        np.testing.assert_allclose(camera_steps(poses)[:-1], traj.step[:-1], atol=1e-9)
        runs.append(traj)
    assert len(runs[0].t_s) == 251 and runs[0].t_s[-1] == pytest.approx(1.0)
    for other in runs[1:]:
        np.testing.assert_allclose(other.hole_pose, runs[0].hole_pose, atol=1e-9)
        np.testing.assert_allclose(other.error_m, runs[0].error_m, atol=1e-12)


def test_a_start_the_servo_refuses_is_reported() -> None:
    with pytest.raises(ServoRefused, match=r"at t = 0\.000 s: desired axis 85 deg off"):
        run_ideal_loop(load_settings(None), pose_to_matrix(0.0, 0.0, 0.9, 0.0, 85.0, 0.0), 1.0)


def test_with_a_mount_error_the_true_camera_still_reaches_the_goal_by_another_path() -> None:
    # [vision.synthetic] mount: the camera truly there, the steps sent through [camera.mount]
    true = {"x": 0.1, "y": 0.02, "z": -0.01, "a": 3.0, "b": 2.0, "c": -4.0}
    settings = load_settings(None, vision={"synthetic": {"mount": true}})
    traj = run_ideal_loop(settings, START, 40.0)
    np.testing.assert_allclose(pose_to_matrix(*traj.hole_pose[0]), START, atol=1e-12)
    assert traj.position_error_mm[-1] < 0.1 and traj.axis_error_deg[-1] < 0.01
    # the camera no longer moves by the step the servo commanded: the mount turns it
    poses = [pose_to_matrix(*row) for row in traj.hole_pose[:50]]
    assert not np.allclose(camera_steps(poses)[:-1], traj.step[:49], atol=1e-4)
