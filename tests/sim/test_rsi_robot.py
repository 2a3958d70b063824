"""The robot side of RSI as a pure state machine: IPOC matching, late cycles and Delay, the
ETHERNET Timeout, HOLDON, Stop, and rejected answers by kind. No sockets, no clock."""

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi.protocol import CartesianPose, SensorAnswer, build_sen, parse_rob
from sim.poscorr import Poscorr
from sim.robot_model import RobotConfig, RobotModel
from sim.rsi_robot import RSI_TIMEOUT_MESSAGE, RsiRobot, RsiSetup


def make_robot(robot_cfg: RobotConfig | None = None, **setup) -> RsiRobot:
    model = RobotModel(robot_cfg or RobotConfig())
    return RsiRobot(RsiSetup(**setup), model, model.start())


def sen(ipoc: str, x_mm: float = 0.0, c_deg: float = 0.0, sentype: str = "ImFree", **kw) -> bytes:
    return build_sen(
        SensorAnswer(ipoc, CartesianPose(x_mm, 0.0, 0.0, 0.0, 0.0, c_deg), **kw), sentype
    )


def cycle(robot: RsiRobot, *answers: bytes):
    """Send the open packet, deliver the answers, close the cycle."""
    robot.sent(robot.cycle, 0.0)
    for data in answers:
        robot.on_datagram(data, 0.0001)
    robot.prepare()
    return robot.close_cycle()


def test_packets_carry_the_default_send_list_and_step_the_ipoc():
    robot = make_robot(ipoc_start=5000, ipoc_step=4)
    frame = parse_rob(robot.open_packet())
    assert frame.rob_type == "KUKA" and frame.ipoc == "5000"
    assert frame.rist is not None and frame.rsol is not None
    assert frame.aipos is not None and frame.asipos is not None and frame.delay == 0
    assert frame.eipos is None
    result = cycle(robot, sen("5000"))
    assert parse_rob(result.packet).ipoc == "5004"
    assert not result.record.late and result.record.ipoc == "5000"


def test_send_list_and_user_elements_follow_the_setup():
    robot = make_robot(send=("RIst", "Delay"), send_extra={"DiL": "0", "Digout": {"o1": "0"}})
    frame = parse_rob(robot.open_packet())
    assert frame.rsol is None and frame.aipos is None and frame.rist is not None
    assert frame.extra["DiL"] == "0" and frame.extra["Digout"]["o1"] == "0"


def test_a_matching_answer_moves_the_setpoint_by_its_rkorr():
    robot = make_robot()
    x0 = parse_rob(robot.open_packet()).rsol.x_mm
    result = cycle(robot, sen(robot.ipoc, x_mm=0.5))
    assert parse_rob(result.packet).rsol.x_mm == pytest.approx(x0 + 0.5, abs=1e-4)
    assert robot.answered == 1 and robot.late == 0


def test_late_cycles_count_up_in_delay_and_reset_when_consecutive():
    robot = make_robot()
    delays = []
    for answered in (False, False, True, False):
        result = cycle(robot, *([sen(robot.ipoc)] if answered else []))
        delays.append(parse_rob(result.packet).delay)
    assert delays == [1, 2, 0, 1]
    assert robot.late == 3 and robot.max_consecutive_late == 2


def test_cumulative_delay_never_resets():
    robot = make_robot(timeout_mode="cumulative")
    delays = []
    for answered in (False, True, False, True):
        result = cycle(robot, *([sen(robot.ipoc)] if answered else []))
        delays.append(parse_rob(result.packet).delay)
    assert delays == [1, 1, 2, 2]


@pytest.mark.parametrize("mode, stops_at", [("consecutive", None), ("cumulative", 4)])
def test_timeout_budget_consecutive_or_cumulative(mode, stops_at):
    # Late, late, answered, repeated: never 3 in a row, but the 3rd late overall is cycle 4.
    robot = make_robot(timeout_budget=3, timeout_mode=mode)
    halted = None
    for k in range(9):
        result = cycle(robot, *([sen(robot.ipoc)] if k % 3 == 2 else []))
        if result.halt is not None:
            halted = k + 1 if halted is None else halted
            break
    if stops_at is None:
        assert halted is None
    else:
        assert halted == stops_at
        assert result.halt.kind == "rsi_timeout" and result.packet is None
        assert result.halt.reason.startswith(RSI_TIMEOUT_MESSAGE)


def test_silent_sensor_stops_at_the_budget_with_the_kuka_message():
    robot = make_robot(timeout_budget=100)
    halts = [cycle(robot).halt for _ in range(100)]
    assert halts[:99] == [None] * 99 and robot.late == 100
    assert halts[99].kind == "rsi_timeout"
    assert (
        "KSS29002 Signal flow (running): Object ETHERNET1 returns error RSITimeout"
        in halts[99].reason
    )


@pytest.mark.parametrize("holdon, expected_mm", [(False, 0.5), (True, 1.5)])
def test_holdon_zero_or_repeat_on_late_cycles(holdon, expected_mm):
    robot = make_robot(holdon=(holdon,) * 6)
    x0 = parse_rob(robot.open_packet()).rsol.x_mm
    cycle(robot, sen(robot.ipoc, x_mm=0.5))
    cycle(robot)
    result = cycle(robot)
    assert parse_rob(result.packet).rsol.x_mm == pytest.approx(x0 + expected_mm, abs=1e-4)


def test_stop_ends_cleanly_with_the_reason_unless_not_wired():
    robot = make_robot()
    result = cycle(robot, sen(robot.ipoc, stop=True, estr="at the hole"))
    assert result.halt is not None and result.halt.kind == "sensor_stop"
    assert "Stop=1" in result.halt.reason and "at the hole" in result.halt.reason
    unwired = make_robot(reads_stop=False)
    assert cycle(unwired, sen(unwired.ipoc, stop=True)).halt is None


def test_rejected_answers_are_counted_by_kind_and_leave_the_cycle_late():
    robot = make_robot(ipoc_start=100, ipoc_step=4)
    cycle(robot, sen("100"))  # cycle 0 answered; now cycle 1 (IPOC 104) is open
    bad = [
        b"<Sen Type='ImFree'><RKorr X='0'",  # malformed XML
        sen("104", sentype="Other"),  # wrong Type
        sen("105"),  # never sent
        sen("100"),  # cycle 0's: too late
        b'<Sen Type="ImFree"><IPOC>104</IPOC></Sen>',  # no RKorr
        b'<Sen Type="ImFree"><RKorr X="nan" Y="0" Z="0" A="0" B="0" C="0"/><IPOC>104</IPOC></Sen>',
        sen("104", x_mm=5000.0),  # absurd
    ]
    result = cycle(robot, *bad)
    assert result.record.late
    assert dict(robot.invalid) == {
        "malformed": 1,
        "wrong_type": 1,
        "wrong_ipoc": 1,
        "stale_ipoc": 1,
        "missing_rkorr": 1,
        "non_finite": 1,
        "absurd": 1,
    }
    assert robot.protocol_errors["malformed XML"] == 1
    cycle(robot, sen(robot.ipoc), sen(robot.ipoc))  # the second one is a duplicate
    assert robot.invalid["duplicate"] == 1 and robot.answered == 2


def test_an_answer_after_prepare_still_counts():
    robot = make_robot()
    robot.sent(0, 0.0)
    robot.prepare()  # the late variant is ready ...
    robot.on_datagram(sen(robot.ipoc, x_mm=0.3), 0.0035)  # ... but the answer makes it in time
    result = robot.close_cycle()
    assert not result.record.late
    assert list(robot.rtt_s) == [pytest.approx(0.0035)]


def test_a_motion_fault_stops_rsi_naming_the_axis():
    robot = make_robot(RobotConfig(poscorr=Poscorr(frame="tool")))
    result = cycle(robot, sen(robot.ipoc, c_deg=3.0))
    assert result.halt is not None and result.halt.kind == "motion_fault"
    assert "A6 axis speed" in result.halt.reason


def test_setup_is_checked():
    with pytest.raises(ValueError, match="unknown SEND"):
        RsiSetup(send=("RIst", "Bogus"))
    with pytest.raises(ValueError):
        dataclasses.replace(RsiSetup(), timeout_budget=0)


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=600))
def test_arbitrary_bytes_are_counted_never_raised(data):
    robot = make_robot()
    robot.on_datagram(data, 0.0)
    assert sum(robot.invalid.values()) == 1


finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.tuples(*(finite,) * 6), min_size=1, max_size=5), st.sampled_from(["base", "tool"])
)
def test_any_finite_answers_give_a_state_or_a_clean_halt(rkorrs, frame):
    robot = make_robot(RobotConfig(poscorr=Poscorr(frame=frame)))
    for values in rkorrs:
        result = cycle(robot, build_sen(SensorAnswer(robot.ipoc, CartesianPose(*values)), "ImFree"))
        if result.halt is not None:
            assert result.halt.kind == "motion_fault" and result.packet is None
            break
        assert parse_rob(result.packet).ipoc == robot.ipoc
