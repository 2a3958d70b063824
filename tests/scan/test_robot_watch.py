"""RobotWatch: what the scan learns from the core's events (fed real core replies)."""

from __future__ import annotations

import numpy as np

from fvs_rsi.scan.robot_watch import RobotWatch
from fvs_rsi.service.core import ServiceCore
from sim import paper_scenario
from tests.helpers import CYCLE_S, HOLE, paper_settings, rob_packet

START = paper_scenario.flange_start_matrix()


def feed(core: ServiceCore, watch: RobotWatch, ipocs: range, t0_s: float) -> None:
    for k, ipoc in enumerate(ipocs):
        now_s = t0_s + k * CYCLE_S
        reply = core.on_datagram(rob_packet(ipoc, START), now_s)
        assert reply is not None
        watch.on_reply(now_s, reply)


def test_arrival_needs_the_error_below_the_threshold_for_the_hold_time() -> None:
    core = ServiceCore(paper_settings())
    core.hold_hole(HOLE)
    watch = RobotWatch(settle_hold_s=0.1)
    feed(core, watch, range(1000, 1040, 4), 0.0)
    assert watch.cycles == 10 and watch.wake.is_set() and watch.error_norm is not None
    watch.expect_arrival(settle_m=10.0)  # any error is below this: arrival is the hold time
    feed(core, watch, range(1040, 1040 + 4 * 40, 4), 10 * CYCLE_S)
    assert watch.arrived_s is not None
    # Two cycles skipped for the new target, then 0.1 s of cycles below the threshold.
    settled_since_s = (10 + 2) * CYCLE_S
    assert 0.1 <= watch.arrived_s - settled_since_s <= 0.1 + CYCLE_S
    watch.expect_arrival(settle_m=1e-9)  # never reached
    feed(core, watch, range(2000, 2400, 4), 50 * CYCLE_S)
    assert watch.arrived_s is None and watch.problem is None


def test_a_new_session_and_a_stop_become_the_scans_problem() -> None:
    core = ServiceCore(paper_settings())
    watch = RobotWatch(settle_hold_s=0.1)
    feed(core, watch, range(1000, 1040, 4), 0.0)
    assert watch.problem is None  # the first session is the connection itself
    feed(core, watch, range(9000, 9040, 4), 5.0)  # after a silence: a new session
    assert watch.problem == "the robot started a new RSI session during the scan"
    stopping = RobotWatch(settle_hold_s=0.1)
    core.request_stop("envelope")
    feed(core, stopping, range(9040, 9080, 4), 5.2)
    assert stopping.problem == "the service stopped the robot: envelope"


def test_tcp_history_comes_from_the_answered_cycles() -> None:
    core = ServiceCore(paper_settings())
    watch = RobotWatch(settle_hold_s=0.1)
    assert watch.tcp_at(0.0, 0.01) is None
    feed(core, watch, range(1000, 1040, 4), 0.0)
    pose = watch.tcp_at(0.02, 0.01)
    assert pose is not None and np.allclose(pose, START, atol=1e-6)
    assert watch.tcp_at(1.0, 0.01) is None
