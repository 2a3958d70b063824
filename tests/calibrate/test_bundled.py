"""The bundled calibration cell: the true camera starts at the first pose, clear of gimbal
lock; the config is placed on loopback with the synthetic camera and the faster gains."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fvs_rsi.calibrate import bundled as cell
from fvs_rsi.calibrate.poses import calibration_viewpoints
from fvs_rsi.pose import invert, make_transform, matrix_to_pose, rot_z_deg
from sim.scan_cell import SyntheticViewpointCamera


def config(tmp_path: Path) -> Path:
    path = tmp_path / "c.toml"
    path.write_text(
        '[vision]\nsource = "realsense"\n[control]\nbeta_p = 0.001\n'
        "[vision.synthetic]\n"
        "mount = { x = 0.05, y = -0.03, z = 0.08, a = 5.0, b = -3.0, c = 2.0 }\n"
    )
    return path


def test_the_true_camera_starts_at_the_first_pose(tmp_path: Path) -> None:
    s = cell.calibration_settings(config(tmp_path))
    first = calibration_viewpoints(15)[0]
    start = cell.robot_start(s, first)
    t_hole_cam = invert(cell.true_hole(s)) @ start @ cell.true_mount(s)
    nominal = first.t_hole_cam()
    assert np.allclose(t_hole_cam[:3, 3], nominal[:3, 3])
    assert np.allclose(t_hole_cam[:3, 2], nominal[:3, 2])  # the optical axis; the roll is free
    assert abs(abs(matrix_to_pose(start)[4]) - 90.0) > 30.0  # B far from gimbal lock


def test_the_config_is_placed_in_the_bundled_cell(tmp_path: Path) -> None:
    s = cell.calibration_settings(config(tmp_path))
    assert s.vision.source == "synthetic" and s.rsi.host == "127.0.0.1" and s.rsi.port == 0
    assert s.control.beta_p == s.control.beta_r == cell.BUNDLED_BETA
    assert s.scan.settle_m <= cell.BUNDLED_SETTLE_M
    assert s.vision.synthetic.mount is not None and s.vision.synthetic.mount.a == 5.0


@pytest.mark.parametrize("count", [15, 40])
def test_every_pose_keeps_the_whole_rim_in_view(tmp_path: Path, count: int) -> None:
    # The tilts reach 25° (the t_z observability, calibrate/poses.py): at 0.45 m that puts the
    # hole 0.21 m off the image centre; its rim, with the detector's margin, must stay inside.
    s = cell.calibration_settings(config(tmp_path))
    camera = SyntheticViewpointCamera(s.vision)
    roll = make_transform(rot_z_deg(cell.START_ROLL_DEG), (0.0, 0.0, 0.0))
    for i, vp in enumerate(calibration_viewpoints(count)):
        frame = camera(cell.true_hole(s) @ vp.t_hole_cam() @ roll, 1, seed=i)[0]
        assert frame.hole_visible, f"pose {i} ({vp}): the rim is not fully in view"
