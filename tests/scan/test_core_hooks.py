"""The two ServiceCore hooks the scan drives: hold_hole and set_target (a pure closed loop)."""

import math

import numpy as np
import pytest

from fvs_rsi.config import Settings
from fvs_rsi.control.rkorr import apply_relative_correction
from fvs_rsi.control.supervisor import State
from fvs_rsi.pose import angle_between_deg, invert, matrix_to_pose, rotation_angle_deg
from fvs_rsi.protocol.messages import CartesianPose, RobotFrame
from fvs_rsi.protocol.rob import build_rob
from fvs_rsi.protocol.sen import parse_sen
from fvs_rsi.scan.grid import Viewpoint
from fvs_rsi.service.core import ServiceCore
from sim import paper_scenario
from tests.helpers import CYCLE_S, HOLE, MOUNT, paper_settings


def scan_settings() -> Settings:
    return paper_settings(control={"beta_p": 0.01, "beta_r": 0.01})


class Robot:
    """Applies every answer exactly (BASE corrections), no observations ever."""

    def __init__(self, core: ServiceCore) -> None:
        self.core = core
        self.t = paper_scenario.flange_start_matrix()
        self.k = 0
        self.max_mm = self.max_deg = 0.0

    def run(self, seconds: float) -> None:
        for _ in range(round(seconds / CYCLE_S)):
            x, y, z, a, b, c = matrix_to_pose(self.t)
            rist = CartesianPose(x * 1e3, y * 1e3, z * 1e3, a, b, c)
            data = build_rob(RobotFrame(ipoc=str(1000 + 4 * self.k), rist=rist, delay=0))
            korr = parse_sen(self.core.on_datagram(data, self.k * CYCLE_S).payload).rkorr
            t_next = apply_relative_correction(
                self.t,
                (korr.x_mm * 1e-3, korr.y_mm * 1e-3, korr.z_mm * 1e-3),
                (korr.a_deg, korr.b_deg, korr.c_deg),
                "base",
            )
            rel = invert(self.t @ MOUNT) @ (t_next @ MOUNT)
            self.max_mm = max(self.max_mm, float(np.linalg.norm(rel[:3, 3])) * 1e3)
            self.max_deg = max(self.max_deg, rotation_angle_deg(rel[:3, :3]))
            self.t = t_next
            self.k += 1

    def off_viewpoint(self, vp: Viewpoint) -> tuple[float, float]:
        """Camera position (mm) and optical-axis (deg) error against the viewpoint."""
        actual = invert(HOLE) @ self.t @ MOUNT
        nominal = vp.t_hole_cam()
        mm = float(np.linalg.norm(actual[:3, 3] - nominal[:3, 3])) * 1e3
        return mm, angle_between_deg(actual[:3, 2], nominal[:3, 2])


def test_held_hole_and_targets_move_the_camera_from_viewpoint_to_viewpoint() -> None:
    core = ServiceCore(scan_settings())
    robot = Robot(core)
    robot.run(0.2)
    assert core.state is State.WAITING and robot.max_mm == 0.0  # no hole pose: no motion
    core.hold_hole(HOLE)
    for vp in (Viewpoint(0.8, 0.0, 0.0, 0.0), Viewpoint(0.8, 0.1, 10.0, -10.0)):
        core.set_target(vp.target())
        robot.run(12.0)
        mm, deg = robot.off_viewpoint(vp)
        assert mm < 1.0 and deg < 0.1
        assert core.state is State.TRACKING and core.last_error_norm < 1e-3
    assert robot.max_mm <= 0.2 + 1e-6 and robot.max_deg <= 0.16 + 1e-6
    assert robot.max_mm > 0.199  # it ran at the cap: the limits were what held it
    assert core.last_vision_age_s is None  # driven by the held pose, not by the camera


def test_releasing_the_hole_ramps_down_to_rest() -> None:
    core = ServiceCore(scan_settings())
    robot = Robot(core)
    core.hold_hole(HOLE)
    core.set_target(Viewpoint(0.6, 0.0, 0.0, 0.0).target())
    robot.run(1.0)
    core.hold_hole(None)
    robot.run(0.5)
    assert core.state is State.HOLDING
    before = robot.t.copy()
    robot.run(0.1)
    np.testing.assert_allclose(robot.t, before)


def test_held_pose_must_be_finite() -> None:
    core = ServiceCore(scan_settings())
    bad = HOLE.copy()
    bad[0, 3] = math.nan
    with pytest.raises(ValueError, match="finite 4x4"):
        core.hold_hole(bad)
    with pytest.raises(ValueError, match="finite 4x4"):
        core.hold_hole(np.eye(3))
