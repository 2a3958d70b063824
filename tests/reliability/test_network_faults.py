"""Network faults between the robot and the service: lost packets and answers, outages below
and above the ETHERNET Timeout budget, duplicated and reordered packets.

Pure runs (ServiceCore against the emulator's robot state machine, sim.faults deciding) check
the exact figures; the UDP runs (the emulator process with its fault options, the service, the
synthetic camera worker) check that the real loop does the same. Accounting used throughout:
a cycle is late when no answer with its IPOC arrived in it, so

    late = packets lost + answers lost + answers that arrived after their cycle (stale_ipoc)

whatever the machine's load does to the timing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi.protocol.messages import CartesianPose, RobotFrame
from fvs_rsi.protocol.rob import build_rob
from fvs_rsi.protocol.sen import parse_sen
from fvs_rsi.service.bundled import demo_settings
from fvs_rsi.service.core import ServiceCore
from sim import paper_scenario
from sim.faults import FaultConfig
from tests.reliability import checks
from tests.reliability.pure_loop import Camera, run_pure_loop
from tests.reliability.udp_runs import (
    Session,
    run_sessions,
    session_slice,
    strictly_increasing,
    time_of_cycle,
)

# SCHED_FIFO where permitted (root here and in CI), as a cell runs it: the service at 10, the
# emulator at 20 (see tests/service/test_closed_loop_timing.py). The pure runs ignore it.
SETTINGS = demo_settings(realtime_priority=10)
TAU = SETTINGS.control.cycle_s
ZERO = CartesianPose(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


# --- pure: exact --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "faults"),
    [
        ("1% loss (pure)", FaultConfig(drop_packets=0.01, drop_answers=0.01, seed=1)),
        ("outage 50 cycles (pure)", FaultConfig(outage_start_cycle=750, outage_cycles=50)),
    ],
)
def test_lost_cycles_never_make_the_robot_jump(name: str, faults: FaultConfig, figures) -> None:
    run = run_pure_loop(SETTINGS, 6.0, Camera(), faults)
    lost = run.faults["dropped_packets"] + run.faults["dropped_answers"]
    lost += run.faults["outage_packets"]
    assert run.halt is None and run.cycles == 1500
    assert lost > 0 and int(run.late.sum()) == lost == run.robot.late
    # In a late cycle the robot applies nothing (HOLDON = 0); the next steps then ramp up from
    # rest at [safety] decel instead of resuming at the step last sent.
    growth = checks.assert_robot_never_jumps_up(run.robot_camera_mm, SETTINGS)
    steps = checks.sent_steps(run.core.records, SETTINGS)
    checks.assert_within_limits(steps, SETTINGS)
    checks.assert_smooth(steps, SETTINGS, late_ipocs=run.late_ipocs)
    assert run.core.counters.vetoed == 0 and run.core.counters.sessions == 1
    fault_end_s = 3.2 if faults.outage_cycles else 0.5
    conv = checks.assert_converging(steps, SETTINGS, fault_end_s, rate_mm_s=20.0)
    figures.update(
        scenario=name,
        cycles=run.cycles,
        late=int(run.late.sum()),
        rejected=f"{lost} cycles lost",
        robot_growth_um=round(growth, 2),
        **conv,
        **checks.step_figures(steps, late_ipocs=run.late_ipocs),
    )
    if faults.outage_cycles:
        end_s = (faults.outage_start_cycle + faults.outage_cycles) * TAU
        speed = checks.speed_before(steps, faults.outage_start_cycle * TAU)
        figures["recovery_s"] = checks.recovery_s(steps, end_s, speed)
        assert figures["recovery_s"] is not None and figures["recovery_s"] < 0.5


def test_duplicated_packets_change_nothing_the_robot_does(figures) -> None:
    clean = run_pure_loop(SETTINGS, 3.0, Camera())
    doubled = run_pure_loop(SETTINGS, 3.0, Camera(), FaultConfig(duplicate_packets=0.05, seed=3))
    n = doubled.faults["duplicated_packets"]
    assert n > 0
    # Every duplicate got a zero answer, which the robot refused as a second answer to its
    # cycle; the robot moved exactly as without duplicates: no correction applied twice.
    assert doubled.core.session.duplicates == n == doubled.core.counters.zero_answers
    assert doubled.robot.invalid["duplicate"] == n and doubled.robot.late == 0
    np.testing.assert_array_equal(doubled.robot.state.t_cmd, clean.robot.state.t_cmd)
    figures.update(
        scenario="duplicated packets 5% (pure)",
        cycles=doubled.cycles,
        late=doubled.robot.late,
        rejected=f"{n} duplicates answered zero",
    )


def _packet(ipoc: int) -> bytes:
    rist = CartesianPose(*paper_scenario.FLANGE_START_MM_DEG)
    return build_rob(RobotFrame(ipoc=str(ipoc), rist=rist, delay=0))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(min_value=0, max_value=16), min_size=1, max_size=120))
def test_only_a_newer_ipoc_is_answered_as_a_new_cycle(offsets: list[int]) -> None:
    """Any order within the reordering window (64 IPOC units = 16 cycles; farther is a jump,
    see tests/protocol/test_session.py), with repeats: an IPOC gets a (possibly non-zero)
    correction only if it is newer than every IPOC before it; duplicates and stale ones get
    exactly zero. A packet arrives no earlier than its cycle (the robot's clock)."""
    core = ServiceCore(SETTINGS)
    t_base_hole = paper_scenario.hole_in_base()
    core.hold_hole(t_base_hole)  # a hole pose from the start, so new cycles do move
    newest = -1
    for k, off in enumerate(offsets):
        ipoc = 1_000_000 + 4 * off
        now_s = max(offsets[: k + 1]) * TAU + k * 1e-5
        answer = parse_sen(core.on_datagram(_packet(ipoc), now_s).payload)
        assert answer.ipoc == str(ipoc)
        if ipoc > newest:
            newest = ipoc
        else:
            assert answer.rkorr == ZERO
    assert core.counters.cycles == len(set(_running_max(offsets)))


def _running_max(values: list[int]) -> list[int]:
    out, best = [], -1
    for v in values:
        if v > best:
            best = v
            out.append(v)
    return out


# --- UDP: the real loop -------------------------------------------------------------------------


def _udp_checks(run, tmp_path: Path, session: int = 0) -> tuple[checks.SentSteps, checks.RobotSide]:
    """No crash, nothing above the limits or non-finite, no jump: from the service's records
    and from the robot's own trajectory."""
    assert run.exit_code == 0
    totals = run.totals
    assert totals["vetoed"] == 0 and totals["unanswerable"] == 0
    emu = run.sessions[session].emu
    robot = checks.robot_side(tmp_path / f"session{session}" / "emulator_trajectory.csv", SETTINGS)
    steps = checks.sent_steps(run.records[session_slice(run, session)], SETTINGS)
    checks.assert_within_limits(steps, SETTINGS)
    checks.assert_smooth(steps, SETTINGS, emu["setup"]["ipoc_step"], robot.late_ipocs)
    checks.assert_emulator_within_limits(emu, SETTINGS)
    checks.assert_robot_never_jumps_up(robot.camera_mm, SETTINGS)
    return steps, robot


def _lost(emu: dict) -> int:
    f = emu["faults"]
    return f["dropped_packets"] + f["dropped_answers"] + f["outage_packets"] + f["outage_answers"]


def _late_accounting(emu: dict) -> None:
    """Every late cycle is told by a fault or by an answer that came after its cycle, but for
    the last cycle: its late answer would come after the emulator stopped listening."""
    told = _lost(emu) + emu["invalid"].get("stale_ipoc", 0)
    assert told <= emu["late"] <= told + 1, emu


def _udp_figures(name: str, run, steps, robot, session: int = 0, **more) -> dict:
    emu = run.sessions[session].emu
    tau_figs = checks.step_figures(steps, emu["setup"]["ipoc_step"], robot.late_ipocs)
    return {
        "scenario": name,
        "cycles": emu["cycles"],
        "late": emu["late"],
        "robot_growth_um": round(float(np.diff(robot.camera_mm).max(initial=0.0)) * 1e3, 2),
        "rtt_p99_us": emu["rtt_us"]["p99"],
        **tau_figs,
        **more,
    }


@pytest.mark.asyncio
async def test_one_percent_loss_over_udp(tmp_path: Path, figures) -> None:
    args = ("--drop-packets", "0.01", "--drop-answers", "0.01", "--seed", "1")
    run = await run_sessions(SETTINGS, tmp_path, [Session(4.0, args)])
    emu = run.sessions[0].emu
    assert run.sessions[0].exit_code == 0 and not emu["stopped"]
    steps, robot = _udp_checks(run, tmp_path)
    f = emu["faults"]
    assert f["dropped_packets"] > 0 and f["dropped_answers"] > 0
    _late_accounting(emu)
    assert run.totals["packets"] == emu["cycles"] - f["dropped_packets"]
    conv = checks.assert_converging(steps, SETTINGS, steps.t_s[0] + 1.0)
    figures.update(
        _udp_figures(
            "1% loss of packets and answers",
            run,
            steps,
            robot,
            rejected=f"{f['dropped_packets']} packets + {f['dropped_answers']} answers lost; "
            f"{emu['invalid'].get('stale_ipoc', 0)} answers late",
            **conv,
        )
    )


@pytest.mark.asyncio
async def test_outage_below_the_timeout_budget(tmp_path: Path, figures) -> None:
    start, length = 500, 50  # 2.0 s in, 0.2 s: half the ETHERNET Timeout of 100 cycles
    args = ("--outage-at", str(start), "--outage-cycles", str(length))
    run = await run_sessions(SETTINGS, tmp_path, [Session(4.0, args)])
    emu = run.sessions[0].emu
    assert run.sessions[0].exit_code == 0 and not emu["stopped"]  # RSI rode through it
    steps, robot = _udp_checks(run, tmp_path)
    assert emu["faults"]["outage_packets"] == length
    assert length <= emu["max_consecutive_late"] < emu["setup"]["timeout_budget"]
    _late_accounting(emu)
    assert run.totals["sessions"] == 1  # 0.2 s of silence is not a new RSI session
    t_start = time_of_cycle(run, 0, start - 1)
    t_end = time_of_cycle(run, 0, start + length)
    recovery = checks.recovery_s(steps, t_end, checks.speed_before(steps, t_start))
    assert recovery is not None and recovery < 1.0
    conv = checks.assert_converging(steps, SETTINGS, t_end)
    figures.update(
        _udp_figures(
            "outage of 50 cycles (0.2 s)",
            run,
            steps,
            robot,
            rejected=f"{_lost(emu)} packets lost in the outage; "
            f"{emu['invalid'].get('stale_ipoc', 0)} answers late",
            recovery_s=round(recovery, 3),
            **conv,
        )
    )


@pytest.mark.asyncio
async def test_outage_past_the_timeout_budget_then_a_new_session(tmp_path: Path, figures) -> None:
    start, length = 500, 150  # 2.0 s in, 0.6 s: past the ETHERNET Timeout of 100 cycles
    args = ("--outage-at", str(start), "--outage-cycles", str(length))
    sessions = [Session(3.0, args), Session(2.5, from_previous_pose=True)]
    run = await run_sessions(SETTINGS, tmp_path, sessions)
    first, second = run.sessions[0].emu, run.sessions[1].emu
    # The robot: KSS29002 RSITimeout after 100 late cycles in a row (exit 3), the program
    # stops; the operator starts RSI again and a second session runs to its end.
    assert run.sessions[0].exit_code == 3 and first["stop_kind"] == "rsi_timeout"
    assert first["max_consecutive_late"] == first["setup"]["timeout_budget"]
    assert first["cycles"] == start + first["setup"]["timeout_budget"]  # the outage did it
    assert run.sessions[1].exit_code == 0 and not second["stopped"]
    # The service: it noticed the silence (a new session from rest), and serves the new one.
    totals = run.totals
    assert totals["sessions"] == 2
    steps0, robot0 = _udp_checks(run, tmp_path, 0)
    steps1, _ = _udp_checks(run, tmp_path, 1)
    _late_accounting(first)
    _late_accounting(second)
    assert steps1.state[0] == "waiting" and steps1.speed_mm[0] == 0.0  # from rest
    assert "tracking" in steps1.state
    end0 = checks.position_error_mm(steps0, SETTINGS)[-1]
    conv = checks.assert_converging(steps1, SETTINGS, steps1.t_s[0])
    assert conv["error_mm"][1] < end0  # closer than where the first session left it
    resumed = next(i for i, s in enumerate(steps1.state) if s == "tracking")
    back = checks.recovery_s(steps1, steps1.t_s[0], checks.speed_before(steps0, steps0.t_s[-1]))
    figures.update(
        _udp_figures(
            "outage of 150 cycles (0.6 s): RSITimeout, then a 2nd session",
            run,
            steps0,
            robot0,
            rejected=f"session 1: {first['late']} late, stopped by {first['stop_kind']}; "
            f"session 2: {second['cycles']} cycles, {second['late']} late",
            recovery_s=None if back is None else round(back, 3),
            resumed_tracking_s=round(float(steps1.t_s[resumed] - steps1.t_s[0]), 3),
            error_mm=(round(float(end0), 1), conv["error_mm"][1]),
            approach_mm_s=conv["approach_mm_s"],
        )
    )
    figures["max_step_mm"] = max(figures["max_step_mm"], checks.max_step(steps1)[0])


@pytest.mark.asyncio
async def test_duplicated_and_reordered_packets(tmp_path: Path, figures) -> None:
    args = ("--duplicate-packets", "0.05", "--reorder-packets", "0.05", "--seed", "2")
    run = await run_sessions(SETTINGS, tmp_path, [Session(4.0, args)])
    emu = run.sessions[0].emu
    assert run.sessions[0].exit_code == 0 and not emu["stopped"]
    steps, robot = _udp_checks(run, tmp_path)
    f, totals = emu["faults"], run.totals
    assert f["duplicated_packets"] > 0 and f["reordered_packets"] > 0
    # Never a stale IPOC answered as a new cycle: the corrections went to ever newer IPOCs,
    # one per IPOC; every duplicate and every stale packet got a zero answer.
    assert strictly_increasing(steps.ipoc)
    assert totals["duplicates"] == f["duplicated_packets"]
    assert 0 < totals["stale"] <= f["reordered_packets"]
    assert totals["zero_answers"] == totals["duplicates"] + totals["stale"]
    assert totals["cycles"] == totals["packets"] - totals["zero_answers"] == len(steps)
    # The robot: each reordered packet left its cycle unanswered; a second answer to a cycle
    # (the zero for a duplicate) was refused, never applied.
    assert emu["late"] >= f["reordered_packets"]
    assert emu["invalid"].get("duplicate", 0) <= f["duplicated_packets"]
    figures.update(
        _udp_figures(
            "5% duplicated + 5% reordered packets",
            run,
            steps,
            robot,
            rejected=f"{totals['duplicates']} duplicates + {totals['stale']} stale answered "
            f"zero; robot refused {emu['invalid'].get('duplicate', 0)} second answers",
        )
    )
