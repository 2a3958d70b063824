"""The POSCORR mirror follows what the robot applied (issue #13): a service stalled for 0.3 s
(a SIGSTOP, a VM pause) answers the queued packets after their cycles; the robot (the
emulator's own state machine and POSCORR, sim.rsi_robot) applies none of them, and the mirror
must not count them either."""

from __future__ import annotations

import collections
from pathlib import Path

import numpy as np
import pytest

from fvs_rsi.service.bundled import emulator_command
from fvs_rsi.service.core import ServiceCore
from sim import paper_scenario
from sim.emulator_cli import build_parser, config_from_args
from sim.robot_model import RobotModel
from sim.rsi_robot import RsiRobot
from tests.helpers import paper_settings as settings
from tests.reliability.checks import sent_steps

TAU = 0.004
PAUSE = range(300, 375)  # 75 cycles = 0.3 s without the service running


def mirror_vs_robot(pause: range, send: tuple[str, ...] = ()) -> tuple[ServiceCore, RsiRobot]:
    s = settings()
    argv = emulator_command(0, 3.0, Path("."), TAU, "base")[3:] + list(send)
    emu_cfg, _ = config_from_args(build_parser().parse_args(argv))
    model = RobotModel(emu_cfg.robot)
    robot = RsiRobot(emu_cfg.rsi, model, model.start())
    core = ServiceCore(s, records=collections.deque())
    core.hold_hole(paper_scenario.hole_in_base())
    packet = robot.open_packet()
    queued: list[bytes] = []
    for k in range(600):
        now = k * TAU
        robot.sent(k, now)
        if k in pause:
            queued.append(packet)  # in the socket's buffer, the service is stopped
        else:
            # Resumed: the backlog first, each answered (after its cycle), then this cycle's.
            for i, data in enumerate([*queued, packet]):
                reply = core.on_datagram(data, now + i * 1e-5)
                if reply is not None:
                    robot.on_datagram(reply.payload, now + 1e-4 + i * 1e-5)
            queued = []
        robot.prepare()
        result = robot.close_cycle()
        assert result.halt is None, result.halt
        assert result.packet is not None
        packet = result.packet
    return core, robot


def applied_translation_m(robot: RsiRobot) -> np.ndarray:
    st = robot.state
    return st.t_cmd[:3, 3] - st.t_start[:3, 3]


def test_a_stalled_service_late_answers_are_not_counted_in_the_mirror() -> None:
    core, robot = mirror_vs_robot(PAUSE)
    assert robot.late >= 75  # the robot applied nothing in the pause
    late_nonzero = sum(1 for r in list(core.records)[300:376] if any(r.korr))
    assert late_nonzero > 0  # the backlog was answered with corrections...
    assert core.counters.discounted >= late_nonzero - 1  # ...which the mirror took back
    mirror = core._acc_t[:3, 3]
    gap_mm = float(np.linalg.norm(mirror - applied_translation_m(robot))) * 1e3
    # What is left is the wire's rounding on ~500 answers (the robot applies them exactly).
    assert gap_mm < 0.01, gap_mm


def test_without_the_pause_nothing_is_discounted() -> None:
    core, robot = mirror_vs_robot(range(0))
    assert core.counters.discounted == 0 and robot.late == 0
    gap_mm = float(np.linalg.norm(core._acc_t[:3, 3] - applied_translation_m(robot))) * 1e3
    assert gap_mm < 0.01, gap_mm
    steps = sent_steps(list(core.records), settings())
    assert steps.finite


@pytest.mark.parametrize("mode", ["consecutive", "cumulative"])
def test_either_delay_count_discounts_only_late_answers(mode: str) -> None:
    core, robot = mirror_vs_robot(PAUSE, ("--timeout-mode", mode))
    gap_mm = float(np.linalg.norm(core._acc_t[:3, 3] - applied_translation_m(robot))) * 1e3
    assert gap_mm < 0.01, (mode, gap_mm)
