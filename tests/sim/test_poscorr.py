"""POSCORR: #RELATIVE / #ABSOLUTE in BASE and TOOL, the accumulated-correction clamps, and
POSCORRMON."""

import numpy as np
import pytest

from fvs_rsi.config import PoscorrLimits
from fvs_rsi.pose import pose_to_matrix, rot_z_deg, rotation_angle_deg
from sim.poscorr import Poscorr, PoscorrMonitor

START = pose_to_matrix(1.4, 0.1, 1.2, 30.0, 10.0, -20.0)


def _run(p: Poscorr, steps, t0=START):
    t = t0
    for dp, dabc in steps:
        out = p.correct(t0, t, dp, dabc)
        t = out.t_base_tcp
    return out


def test_relative_base_adds_increments_along_base_axes():
    out = _run(Poscorr(), [((0.001, 0.0, 0.0), (0.0, 0.0, 0.0))] * 5)
    np.testing.assert_allclose(out.t_base_tcp[:3, 3], START[:3, 3] + [0.005, 0, 0], atol=1e-15)
    np.testing.assert_allclose(out.t_base_tcp[:3, :3], START[:3, :3], atol=1e-15)
    np.testing.assert_allclose(out.acc_trans_m, [0.005, 0.0, 0.0], atol=1e-15)


def test_relative_base_rotation_turns_about_the_tcp_not_the_base_origin():
    out = _run(Poscorr(), [((0.0, 0.0, 0.0), (2.0, 0.0, 0.0))] * 3)
    np.testing.assert_allclose(out.t_base_tcp[:3, 3], START[:3, 3], atol=1e-15)
    np.testing.assert_allclose(out.t_base_tcp[:3, :3], rot_z_deg(6.0) @ START[:3, :3], atol=1e-12)
    assert out.acc_rot_deg == pytest.approx(6.0)


def test_relative_tool_moves_along_the_tool_axes():
    out = _run(Poscorr(frame="tool"), [((0.001, 0.0, 0.0), (0.0, 0.0, 0.0))] * 4)
    np.testing.assert_allclose(
        out.t_base_tcp[:3, 3], START[:3, 3] + 0.004 * START[:3, 0], atol=1e-15
    )
    np.testing.assert_allclose(out.acc_trans_m, [0.004, 0.0, 0.0], atol=1e-15)


def test_absolute_takes_the_total_offset_from_the_start():
    p = Poscorr(mode="absolute")
    out = _run(p, [((0.005, 0.0, 0.0), (0.0, 0.0, 0.0)), ((0.010, 0.0, 0.0), (0.0, 0.0, 0.0))])
    np.testing.assert_allclose(out.t_base_tcp[:3, 3], START[:3, 3] + [0.010, 0, 0], atol=1e-15)


def test_translation_limits_clamp_each_component_and_say_so():
    p = Poscorr(limits=PoscorrLimits(lower_m=(-0.002, -0.5, -0.5), upper_m=(0.003, 0.5, 0.5)))
    out = _run(p, [((0.001, 0.001, 0.0), (0.0, 0.0, 0.0))] * 5)
    assert out.clamped_trans
    np.testing.assert_allclose(out.acc_trans_m, [0.003, 0.005, 0.0], atol=1e-15)
    np.testing.assert_allclose(out.t_base_tcp[:3, 3], START[:3, 3] + [0.003, 0.005, 0], atol=1e-15)
    back = p.correct(START, out.t_base_tcp, (-0.001, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert not back.clamped_trans  # saturated, not wound up: one step back leaves the limit
    assert back.acc_trans_m[0] == pytest.approx(0.002)


def test_rotation_limit_clamps_the_angle_about_the_same_axis():
    p = Poscorr(limits=PoscorrLimits(max_rot_deg=5.0))
    out = _run(p, [((0.0, 0.0, 0.0), (0.0, 2.0, 0.0))] * 4)  # 8° wanted about base Y
    assert out.clamped_rot and out.acc_rot_deg == pytest.approx(5.0)
    rel = out.t_base_tcp[:3, :3] @ START[:3, :3].T
    np.testing.assert_allclose(rel, pose_to_matrix(0, 0, 0, 0, 5.0, 0)[:3, :3], atol=1e-12)
    assert rotation_angle_deg(rel) == pytest.approx(5.0)


def test_poscorrmon_reports_translation_and_rotation_beyond_its_limits():
    p = Poscorr(monitor=PoscorrMonitor(max_trans_m=0.004, max_rot_deg=3.0))
    ok = p.correct(START, START, (0.003, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert ok.monitor_error is None
    far = p.correct(START, ok.t_base_tcp, (0.0, 0.003, 0.0), (0.0, 0.0, 0.0))  # |(3, 3)| > 4 mm
    assert far.monitor_error is not None and "MaxTrans" in far.monitor_error
    turned = p.correct(START, START, (0.0, 0.0, 0.0), (0.0, 0.0, 3.5))
    assert turned.monitor_error is not None and "MaxRotAngle" in turned.monitor_error


def test_describe_names_the_limits_in_robot_units():
    text = Poscorr().describe()
    assert "LowerLim X,Y,Z = -500, -500, -500 mm" in text and "MaxRotAngle = 45 deg" in text
    assert "POSCORRMON MaxTrans = 600 mm" in text
