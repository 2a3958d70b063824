import numpy as np
from PIL import Image

from fvs_rsi.analysis.plots import plot_run
from fvs_rsi.analysis.trajectory_io import Trajectory
from fvs_rsi.config import TargetConfig
from fvs_rsi.control.features import desired_transform
from fvs_rsi.pose import pose_to_matrix


def test_plot_run_writes_the_four_figures(tmp_path) -> None:
    t = np.linspace(0.0, 10.0, 200)
    decay = np.exp(-t / 2.0)
    poses = [
        pose_to_matrix(0.1 * d, 0.15 - 0.1 * d, 0.6 + 0.3 * d, 0.0, 8 * d, 27 * d) for d in decay
    ]
    traj = Trajectory.from_poses(
        t,
        poses,
        np.outer(decay, [0.03, 0.04, 0.14, 0.1, 0.3]),
        np.zeros((200, 6)),
        desired_transform(TargetConfig()),
    )
    paths = plot_run(tmp_path, traj, desired_transform(TargetConfig()), "test")
    assert [p.name for p in paths] == [
        "errors.png",
        "translations.png",
        "rotations.png",
        "convergence.png",
    ]
    for p in paths:
        with Image.open(p) as img:
            assert img.format == "PNG" and img.size == (880, 495)
