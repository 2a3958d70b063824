"""The KR 120's motion per cycle: frames (tool, base), the limits that stop RSI, the lag."""

import numpy as np
import pytest

from fvs_rsi.pose import invert, pose_to_matrix
from sim.kr120 import Kr120
from sim.poscorr import Poscorr, PoscorrMonitor
from sim.robot_model import DEFAULT_START_AXES_DEG, MotionFault, RobotConfig, RobotModel, StartError
from sim.servo_lag import ServoLag

DT = 0.004
TOOL = pose_to_matrix(0.05, 0.0, 0.2, 0.0, 90.0, 0.0)  # a camera-like tool: Z out of the flange
BASE = pose_to_matrix(0.5, -0.2, 0.1, 15.0, 0.0, 0.0)


def _step(model, state, dp=(0.0, 0.0, 0.0), dabc=(0.0, 0.0, 0.0)):
    out = model.step(state, dp, dabc, DT)
    assert not isinstance(out, MotionFault), out
    return out


def test_rist_is_the_tool_in_the_base():
    model = RobotModel(RobotConfig(t_root_base=BASE, t_flange_tool=TOOL))
    state = model.start()
    expected = invert(BASE) @ Kr120().forward(DEFAULT_START_AXES_DEG) @ TOOL
    np.testing.assert_allclose(state.t_act, expected, atol=1e-12)
    np.testing.assert_allclose(state.t_cmd, expected, atol=1e-12)


def test_start_pose_is_reached_through_the_ik():
    target = pose_to_matrix(1.4, 0.0, 1.2, 0.0, 0.0, 0.0)
    state = RobotModel(RobotConfig(start_pose=target)).start()
    np.testing.assert_allclose(state.t_cmd, target, atol=1e-12)
    assert -60.0 < state.axes_cmd_deg[4] < -20.0  # the wrist bent, not at A5 = 0


def test_unreachable_or_out_of_range_start_is_refused():
    with pytest.raises(StartError, match="out of reach"):
        RobotModel(RobotConfig(start_pose=pose_to_matrix(5.0, 0.0, 1.0, 0, 0, 0))).start()
    with pytest.raises(StartError, match="A2"):
        RobotModel(RobotConfig(start_axes_deg=(0.0, 40.0, 0.0, 0.0, 0.0, 0.0))).start()


def test_command_moves_at_once_and_the_actual_pose_follows_after_the_lag():
    model = RobotModel(RobotConfig(lag=ServoLag(delay_cycles=2, time_constant_s=0.0)))
    s0 = model.start()
    s1 = _step(model, s0, dp=(0.001, 0.0, 0.0))
    assert s1.t_cmd[0, 3] - s0.t_cmd[0, 3] == pytest.approx(0.001)
    assert s1.t_act[0, 3] == pytest.approx(s0.t_act[0, 3], abs=1e-12)
    s2 = _step(model, s1)
    s3 = _step(model, s2)
    assert s2.t_act[0, 3] == pytest.approx(s0.t_act[0, 3], abs=1e-12)
    assert s3.t_act[0, 3] == pytest.approx(s1.t_cmd[0, 3], abs=1e-12)
    assert s1.step_m == pytest.approx(0.001)


def test_tcp_speed_above_t1_stops():
    model = RobotModel(RobotConfig())
    out = model.step(model.start(), (0.0011, 0.0, 0.0), (0.0, 0.0, 0.0), DT)  # 275 mm/s
    assert isinstance(out, MotionFault) and out.kind == "tcp_speed"
    assert "275 mm/s" in out.message and "250 mm/s" in out.message


def test_axis_speed_names_the_axis():
    # A TOOL-frame C turn about flange X is A6 alone: 3° in 4 ms = 750°/s > 615°/s.
    model = RobotModel(RobotConfig(poscorr=Poscorr(frame="tool")))
    out = model.step(model.start(), (0.0, 0.0, 0.0), (0.0, 0.0, 3.0), DT)
    assert isinstance(out, MotionFault) and out.kind == "axis_speed" and out.axis == "A6"
    assert "A6 axis speed 750.0 deg/s exceeds its maximum 615 deg/s" in out.message
    ok = model.step(model.start(), (0.0, 0.0, 0.0), (0.0, 0.0, 2.0), DT)  # 500°/s: fine
    assert not isinstance(ok, MotionFault)
    assert ok.axes_cmd_deg[5] == pytest.approx(-2.0)  # A6 turns about -X


def test_software_limit_names_the_axis_and_side():
    axes = (0.0, -70.0, 110.0, 0.0, -40.0, 349.0)
    model = RobotModel(RobotConfig(start_axes_deg=axes, poscorr=Poscorr(frame="tool")))
    state = _step(model, model.start(), dabc=(0.0, 0.0, -0.5))
    state = _step(model, state, dabc=(0.0, 0.0, -0.5))
    out = model.step(state, (0.0, 0.0, 0.0), (0.0, 0.0, -0.5), DT)
    assert isinstance(out, MotionFault) and out.kind == "axis_range" and out.axis == "A6"
    assert out.message.startswith("A6 software limit switch +: commanded 350.50 deg")


def test_poscorrmon_fault_is_reported():
    # POSCORR would allow 45°, POSCORRMON stops at 10°.
    poscorr = Poscorr(mode="absolute", monitor=PoscorrMonitor(max_trans_m=0.6, max_rot_deg=10.0))
    model = RobotModel(RobotConfig(poscorr=poscorr))
    out = model.step(model.start(), (0.0, 0.0, 0.0), (0.0, 0.0, 12.0), DT)
    assert isinstance(out, MotionFault) and out.kind == "poscorrmon"
    assert "12.00 deg exceeds MaxRotAngle 10.00 deg" in out.message


def test_unreachable_command_is_a_fault_not_a_crash():
    # Nearly stretched out already, then half a metre further out in one (absolute) step.
    model_far = RobotModel(
        RobotConfig(
            start_axes_deg=(0.0, -20.0, 30.0, 0.0, -10.0, 0.0),
            poscorr=Poscorr(mode="absolute"),
            max_tcp_speed_m_s=1e3,
        )
    )
    out = model_far.step(model_far.start(), (0.5, 0.0, 0.0), (0.0, 0.0, 0.0), DT)
    assert isinstance(out, MotionFault) and out.kind == "unreachable"
