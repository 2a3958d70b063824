import numpy as np
import pytest

from fvs_rsi.analysis.trajectory_io import (
    COLUMNS,
    Trajectory,
    camera_steps,
    read_trajectory_csv,
    write_trajectory_csv,
)
from fvs_rsi.config import TargetConfig
from fvs_rsi.control.features import desired_transform
from fvs_rsi.pose import invert, make_transform, pose_to_matrix, rotvec_to_matrix

T_DES = desired_transform(TargetConfig())


def sample_trajectory() -> Trajectory:
    rng = np.random.default_rng(0)
    poses = [
        pose_to_matrix(*rng.uniform(-0.2, 0.2, 2), 0.8, *rng.uniform(-20, 20, 3)) for _ in range(7)
    ]
    errors = rng.normal(size=(7, 5)) * 1e-3
    errors[3] = np.nan  # a cycle without a pose
    return Trajectory.from_poses(
        np.arange(7) * 0.004, poses, errors, rng.normal(size=(7, 6)), T_DES
    )


def test_csv_round_trip(tmp_path) -> None:
    traj = sample_trajectory()
    path = tmp_path / "trajectory.csv"
    write_trajectory_csv(path, traj)
    assert path.read_text().splitlines()[0] == ",".join(COLUMNS)
    back = read_trajectory_csv(path)
    for name in ("t_s", "error_m", "hole_pose", "step", "position_error_mm", "axis_error_deg"):
        np.testing.assert_allclose(getattr(back, name), getattr(traj, name), rtol=1e-9, atol=1e-15)
    assert np.isnan(back.error_m[3]).all()


def test_reading_something_else_is_a_clear_error(tmp_path) -> None:
    path = tmp_path / "other.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match=r"not a trajectory\.csv"):
        read_trajectory_csv(path)
    path.write_text(",".join(COLUMNS) + "\n" + ",".join(["1"] * (len(COLUMNS) - 1)) + ",x\n")
    with pytest.raises(ValueError, match="bad value"):
        read_trajectory_csv(path)


def test_camera_steps_recover_the_motion_between_samples() -> None:
    rng = np.random.default_rng(1)
    t_cam_hole = pose_to_matrix(0.1, 0.0, 0.9, 0.0, 8.0, 27.0)
    poses, steps = [t_cam_hole], []
    for _ in range(5):
        dp, drot = rng.normal(size=3) * 1e-3, rng.normal(size=3) * 1e-2
        steps.append((*(dp * 1e3), *np.degrees(drot)))
        poses.append(invert(make_transform(rotvec_to_matrix(drot), dp)) @ poses[-1])
    recovered = camera_steps(poses)
    np.testing.assert_allclose(recovered[:-1], steps, atol=1e-11)
    assert not recovered[-1].any()
