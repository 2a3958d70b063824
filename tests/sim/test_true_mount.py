"""``[vision.synthetic] mount``: the synthetic camera renders from the true mount while the
service believes ``[camera.mount]``; the demo places the hole for the true camera."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from fvs_rsi.config import MountConfig, PoseConfig, VisionConfig
from fvs_rsi.pose import invert, make_transform, pose_to_matrix
from fvs_rsi.service.bundled import demo_settings
from fvs_rsi.vision.frames import CameraPose
from sim import paper_scenario
from sim.synthetic_camera import SyntheticSourceFactory, mount_error

BELIEVED = PoseConfig(x=0.05, b=90.0)
TRUE = PoseConfig(x=0.07, y=-0.01, b=92.0, c=1.0)
# A camera 0.6 m in front of the default hole (x = 2.4 m, z = 1.1 m, axis +x), looking at it.
R_BASE_CAM = np.column_stack(([0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]))


def test_the_mount_error_is_the_believed_camera_to_the_true_one() -> None:
    assert np.array_equal(mount_error(BELIEVED, None), np.eye(4))
    err = mount_error(BELIEVED, TRUE)
    assert np.allclose(BELIEVED.matrix() @ err, TRUE.matrix())


def render(factory: SyntheticSourceFactory, t_base_cam: np.ndarray) -> np.ndarray:
    source = factory()
    source.start()
    try:
        return source.render(CameraPose(time.monotonic(), t_base_cam)).depth
    finally:
        source.stop()


def test_the_synthetic_camera_renders_from_the_true_mount() -> None:
    vision = VisionConfig(synthetic={"mount": TRUE.model_dump()})
    t_base_tcp = make_transform(R_BASE_CAM, (1.8, 0.0, 1.1)) @ invert(BELIEVED.matrix())
    believed_cam = t_base_tcp @ BELIEVED.matrix()  # what the worker hands in
    true_cam = t_base_tcp @ TRUE.matrix()
    seen = render(SyntheticSourceFactory(vision, BELIEVED), believed_cam)
    assert np.array_equal(seen, render(SyntheticSourceFactory(VisionConfig()), true_cam))
    assert not np.array_equal(seen, render(SyntheticSourceFactory(VisionConfig()), believed_cam))


def test_the_demo_starts_the_robot_where_the_true_camera_sees_the_papers_start(
    tmp_path: Path,
) -> None:
    config = tmp_path / "c.toml"
    config.write_text(
        "[camera]\nmount = { x = 0.08, b = 90.0 }\n"
        "[vision.synthetic]\nmount = { x = 0.09, y = 0.01, b = 88.0 }\n"
    )
    s = demo_settings(config)
    assert s.camera.mount == MountConfig(x=0.08, b=90.0)
    assert s.vision.synthetic.mount == MountConfig(x=0.09, y=0.01, b=88.0)
    t_base_hole = s.vision.synthetic.hole.matrix()
    assert np.allclose(t_base_hole, paper_scenario.hole_in_base())  # the same wall
    x, y, z, a, b, c = paper_scenario.flange_start_mm_deg(s.vision.synthetic.mount.matrix())
    flange = pose_to_matrix(x * 1e-3, y * 1e-3, z * 1e-3, a, b, c)
    seen = invert(flange @ s.vision.synthetic.mount.matrix()) @ t_base_hole
    start = pose_to_matrix(*paper_scenario.PAPER_START_HOLE_IN_CAMERA)
    assert np.allclose(seen[:3, 3], start[:3, 3]) and np.allclose(seen[:3, 2], start[:3, 2])


def test_without_a_true_mount_the_demo_is_the_paper_scenario() -> None:
    s = demo_settings(None)
    assert s.camera.mount == paper_scenario.CAMERA_MOUNT == s.vision.synthetic.mount
    assert np.allclose(s.vision.synthetic.hole.matrix(), paper_scenario.hole_in_base())
