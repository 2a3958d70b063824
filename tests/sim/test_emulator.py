"""The emulator on real UDP (loopback, ephemeral ports) against a tiny in-test sensor that
answers through fvs_rsi.protocol. Each run is a few hundred 4 ms cycles (about 1 s).

Timing on a shared machine: a cycle can come out late for reasons of its own, so the motion
tests steer the sensor by what the robot reports (step until RSol has moved 25 mm) and count
the accepted 0.1 mm steps, instead of assuming every answer makes it."""

from __future__ import annotations

import asyncio
import itertools
import math
import time
from collections.abc import Callable

import numpy as np
import pytest

from fvs_rsi.pose import abc_to_matrix, pose_to_matrix
from fvs_rsi.protocol import CartesianPose, RobotFrame, SensorAnswer, build_sen, parse_rob
from sim.emulator import Emulator, EmulatorConfig
from sim.faults import FaultConfig
from sim.poscorr import Poscorr
from sim.robot_model import RobotConfig
from sim.rsi_robot import RsiSetup

pytestmark = pytest.mark.asyncio

Policy = Callable[[RobotFrame], bytes | None]
ZERO = CartesianPose(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def answer(frame: RobotFrame, korr: CartesianPose = ZERO, **kw) -> bytes:
    return build_sen(SensorAnswer(frame.ipoc, korr, **kw), "ImFree")


class Sensor(asyncio.DatagramProtocol):
    def __init__(self, policy: Policy) -> None:
        self.policy = policy
        self.frames: list[RobotFrame] = []
        self.sources: set[tuple[str, int]] = set()
        self.arrivals: list[float] = []

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self.arrivals.append(time.perf_counter())
        frame = parse_rob(data)
        self.frames.append(frame)
        self.sources.add(addr)
        reply = self.policy(frame)
        if reply is not None:
            self.transport.sendto(reply, addr)


def emu_cfg(**kw) -> EmulatorConfig:
    """The tests' emulator: a short busy-wait (they check counts, not send jitter), which keeps
    its CPU use low and its scheduling good on a loaded machine."""
    return EmulatorConfig(spin_s=0.0002, **kw)


async def run_pair(
    policy: Policy,
    cfg: EmulatorConfig,
    timeout_s: float = 10.0,
    attach: Callable[[Emulator], None] | None = None,
):
    loop = asyncio.get_running_loop()
    transport, sensor = await loop.create_datagram_endpoint(
        lambda: Sensor(policy), local_addr=("127.0.0.1", 0)
    )
    try:
        emu = Emulator(cfg, transport.get_extra_info("sockname")[:2])
        if attach is not None:
            attach(emu)
        local = emu.bind()
        summary = await asyncio.wait_for(emu.run(), timeout_s)
    finally:
        transport.close()
    return summary, sensor, local


class StepUntil:
    """Answer `step` until the commanded pose has moved distance_mm (as `along` measures it),
    then zero corrections; `settle` packets later, stop the emulator (the lag has died out)."""

    def __init__(self, distance_mm: float, step: CartesianPose, along, settle: int = 60) -> None:
        self.distance_mm, self.step, self.along, self.settle = distance_mm, step, along, settle
        self.emulator: Emulator | None = None
        self.settled = 0

    def attach(self, emu: Emulator) -> None:
        self.emulator = emu

    def __call__(self, frame: RobotFrame) -> bytes:
        if self.along(frame) < self.distance_mm - 0.05:
            return answer(frame, self.step)
        self.settled += 1
        if self.settled == self.settle and self.emulator is not None:
            self.emulator.stop("target reached and settled")
        return answer(frame)


def mean_interval_s(sensor: Sensor) -> float:
    return (sensor.arrivals[-1] - sensor.arrivals[0]) / (len(sensor.arrivals) - 1)


def accepted_steps(frames: list[RobotFrame], along: Callable[[RobotFrame], float]) -> int:
    moved = np.diff([along(f) for f in frames])
    return int(np.sum(np.isclose(moved, 0.1, atol=2e-4)))


def _xyz(pose: CartesianPose) -> np.ndarray:
    return np.array([pose.x_mm, pose.y_mm, pose.z_mm])


async def test_constant_x_step_moves_rist_by_25_mm_after_the_lag():
    start: list[CartesianPose] = []

    def along_x(frame: RobotFrame) -> float:
        if not start:
            start.append(frame.rsol)
        return frame.rsol.x_mm - start[0].x_mm

    policy = StepUntil(25.0, CartesianPose(0.1, 0.0, 0.0, 0.0, 0.0, 0.0), along_x)
    summary, sensor, local = await run_pair(policy, emu_cfg(), 30.0, policy.attach)
    assert local[1] != 0 and sensor.sources == {local}
    s0 = start[0]
    assert accepted_steps(sensor.frames, along_x) == 250
    assert summary.max_step_mm == pytest.approx(0.1, abs=2e-4)
    final = summary.final_pose  # RIst, settled
    assert final[0] - s0.x_mm == pytest.approx(25.0, abs=2e-3)
    np.testing.assert_allclose(
        final[1:], [s0.y_mm, s0.z_mm, s0.a_deg, s0.b_deg, s0.c_deg], atol=2e-3
    )
    # The servo lag: RIst stays put for the 2-cycle dead time after RSol first moves, then
    # takes α = 1 - exp(-4/12) of the first 0.1 mm step; it never runs ahead of RSol.
    moved = [f.rsol.x_mm - s0.x_mm for f in sensor.frames]
    m = next(i for i, d in enumerate(moved) if d > 0.05)
    trail = [f.rist.x_mm - s0.x_mm for f in sensor.frames[m : m + 3]]
    assert trail[:2] == [0.0, 0.0]
    assert trail[2] == pytest.approx(0.1 * (1.0 - math.exp(-1.0 / 3.0)), abs=2e-4)
    assert all(f.rist.x_mm <= f.rsol.x_mm + 2e-4 for f in sensor.frames)
    assert summary.stop_kind == "caller" and summary.answered + summary.late == summary.cycles


async def test_tool_frame_step_moves_along_the_rotated_tool_x():
    tool = pose_to_matrix(0.03, -0.02, 0.15, 30.0, 60.0, 10.0)
    cfg = emu_cfg(robot=RobotConfig(t_flange_tool=tool, poscorr=Poscorr(frame="tool")))
    start: list[CartesianPose] = []

    def along_tool_x(frame: RobotFrame) -> float:
        if not start:
            start.append(frame.rsol)
        s0 = start[0]
        u = abc_to_matrix(s0.a_deg, s0.b_deg, s0.c_deg)[:, 0]
        return float((_xyz(frame.rsol) - _xyz(s0)) @ u)

    policy = StepUntil(25.0, CartesianPose(0.1, 0.0, 0.0, 0.0, 0.0, 0.0), along_tool_x)
    summary, sensor, _ = await run_pair(policy, cfg, 30.0, policy.attach)
    s0 = start[0]
    u = abc_to_matrix(s0.a_deg, s0.b_deg, s0.c_deg)[:, 0]
    assert abs(u[0]) < 0.9  # the tool's X is far from the base's: a real test of the frame
    assert accepted_steps(sensor.frames, along_tool_x) == 250
    final = np.array(summary.final_pose)
    np.testing.assert_allclose(final[:3], _xyz(s0) + 25.0 * u, atol=3e-3)
    np.testing.assert_allclose(final[3:], [s0.a_deg, s0.b_deg, s0.c_deg], atol=2e-3)


async def test_silent_sensor_stops_rsi_after_the_budget():
    summary, sensor, _ = await run_pair(
        lambda frame: None, emu_cfg(rsi=RsiSetup(timeout_budget=100))
    )
    assert summary.stopped and summary.stop_kind == "rsi_timeout" and summary.exit_code == 3
    assert (
        "KSS29002 Signal flow (running): Object ETHERNET1 returns error RSITimeout"
        in summary.stop_reason
    )
    assert summary.cycles == summary.late == summary.max_consecutive_late == 100
    assert summary.answered == 0 and len(sensor.frames) >= 99  # the last may still be in flight
    assert [f.delay for f in sensor.frames[:4]] == [0, 1, 2, 3]  # Delay D counts the late ones


async def test_a_step_above_the_a6_speed_stops_naming_the_axis():
    cfg = emu_cfg(cycles=100, robot=RobotConfig(poscorr=Poscorr(frame="tool")))
    turn = CartesianPose(0.0, 0.0, 0.0, 0.0, 0.0, 3.0)  # 3° per 4 ms about flange X = A6 alone
    summary, _, _ = await run_pair(lambda f: answer(f, turn), cfg)
    assert summary.stop_kind == "motion_fault" and summary.exit_code == 4
    assert "A6 axis speed 750.0 deg/s exceeds its maximum 615 deg/s" in summary.stop_reason


async def test_a_step_beyond_a_software_limit_stops_naming_the_axis():
    robot = RobotConfig(
        start_axes_deg=(0.0, -70.0, 110.0, 0.0, -40.0, 349.0), poscorr=Poscorr(frame="tool")
    )
    turn = CartesianPose(0.0, 0.0, 0.0, 0.0, 0.0, -0.5)  # A6 +0.5° per cycle: 125°/s, in speed
    summary, _, _ = await run_pair(lambda f: answer(f, turn), emu_cfg(cycles=100, robot=robot))
    assert summary.stop_kind == "motion_fault"
    assert "A6 software limit switch +" in summary.stop_reason
    assert summary.final_commanded_axes[5] == pytest.approx(350.0, abs=0.5)


async def test_wrong_ipoc_and_wrong_type_are_counted_and_leave_cycles_late():
    def policy(frame: RobotFrame) -> bytes:
        if int(frame.ipoc) % 8 == 0:
            return answer(frame.__class__(ipoc=str(int(frame.ipoc) + 1)))
        return build_sen(SensorAnswer(frame.ipoc, ZERO), "NotImFree")

    summary, sensor, _ = await run_pair(policy, emu_cfg(cycles=60))
    assert summary.answered == 0 and summary.late == 60
    assert set(summary.invalid) == {"wrong_ipoc", "wrong_type"}
    assert summary.invalid["wrong_ipoc"] + summary.invalid["wrong_type"] >= len(sensor.frames) - 1
    assert summary.invalid["wrong_ipoc"] >= 25 and summary.invalid["wrong_type"] >= 25


async def test_stop_1_ends_the_correction_cleanly():
    def policy(frame: RobotFrame) -> bytes:
        return answer(frame, stop=len(sensor_frames()) >= 20, estr="done")

    holder: list[list[RobotFrame]] = []

    def sensor_frames() -> list[RobotFrame]:
        return holder[0] if holder else []

    class Recorder(Sensor):
        def __init__(self, p: Policy) -> None:
            super().__init__(p)
            holder.append(self.frames)

    loop = asyncio.get_running_loop()
    transport, _ = await loop.create_datagram_endpoint(
        lambda: Recorder(policy), local_addr=("127.0.0.1", 0)
    )
    try:
        emu = Emulator(emu_cfg(cycles=500), transport.get_extra_info("sockname")[:2])
        summary = await asyncio.wait_for(emu.run(), 10.0)
    finally:
        transport.close()
    assert summary.stopped and summary.stop_kind == "sensor_stop" and summary.exit_code == 0
    assert "Stop=1" in summary.stop_reason and "done" in summary.stop_reason
    assert 20 <= summary.cycles < 100  # soon after the first Stop = 1 (some may come late)


async def test_outage_longer_than_the_budget_ends_in_rsi_timeout():
    faults = FaultConfig(outage_start_cycle=20, outage_cycles=150)
    summary, sensor, _ = await run_pair(answer, emu_cfg(cycles=400, faults=faults))
    assert summary.stop_kind == "rsi_timeout"
    assert summary.cycles <= 120  # 100 late cycles after cycle 20 (or some before)
    assert summary.faults["outage_packets"] == summary.cycles - 20
    assert len(sensor.frames) == 20


async def test_dropped_answers_duplicates_and_reordering_are_survived_and_counted():
    faults = FaultConfig(drop_answers=0.2, duplicate_packets=0.1, reorder_packets=0.1, seed=3)
    summary, sensor, _ = await run_pair(answer, emu_cfg(cycles=300, faults=faults))
    assert not summary.stopped and summary.cycles == 300
    counts = summary.faults
    assert counts["dropped_answers"] > 20 and counts["duplicated_packets"] > 10
    assert counts["reordered_packets"] > 10
    # A held-back packet reaches the sensor only after the next send: its cycle is late.
    assert summary.late >= counts["reordered_packets"]
    assert summary.answered + summary.late == 300
    ipocs = [int(f.ipoc) for f in sensor.frames]
    assert any(b < a for a, b in itertools.pairwise(ipocs))  # reordered on the wire
    assert summary.invalid.get("duplicate", 0) + summary.invalid.get("stale_ipoc", 0) > 0


async def test_delayed_answers_arrive_stale_and_time_out():
    faults = FaultConfig(delay_answers_s=0.010)  # 2.5 cycles
    cfg = emu_cfg(faults=faults, rsi=RsiSetup(timeout_budget=50))
    summary, sensor, _ = await run_pair(answer, cfg)
    assert summary.stop_kind == "rsi_timeout"
    # Each answer comes back after the next send, so none matches (a stall of the robot's own
    # clock on a loaded machine can let the odd one through, as it would on a controller).
    assert summary.answered <= summary.cycles // 10
    assert summary.invalid["stale_ipoc"] >= 40
    # The robot's clock does not wait for answers: packets kept coming every 4 ms, not every
    # 4 + 10 ms (the mean interval; a stalled machine delays packets, then catches up).
    assert mean_interval_s(sensor) == pytest.approx(0.004, abs=1e-3)


async def test_12_ms_cycle_with_ipoc_step_1():
    cfg = emu_cfg(cycles=30, rsi=RsiSetup(cycle_s=0.012, ipoc_step=1, ipoc_start=7))
    summary, sensor, _ = await run_pair(answer, cfg)
    assert [f.ipoc for f in sensor.frames[:3]] == ["7", "8", "9"]
    assert mean_interval_s(sensor) == pytest.approx(0.012, abs=1e-3)
    assert summary.cycles == 30 and summary.setup["cycle_ms"] == 12.0


async def test_extra_send_jitter_shows_in_the_measured_jitter():
    faults = FaultConfig(send_jitter_s=0.001, seed=1)  # uniform 0..1 ms: median 0.5 ms
    summary, _, _ = await run_pair(answer, emu_cfg(cycles=150, faults=faults))
    assert summary.send_jitter_us["p50"] > 300.0


async def test_stop_from_the_caller_ends_the_run():
    loop = asyncio.get_running_loop()
    transport, _ = await loop.create_datagram_endpoint(
        lambda: Sensor(answer), local_addr=("127.0.0.1", 0)
    )
    try:
        emu = Emulator(emu_cfg(), transport.get_extra_info("sockname")[:2])
        loop.call_later(0.2, emu.stop)
        began = time.perf_counter()
        summary = await asyncio.wait_for(emu.run(), 5.0)
        elapsed_s = time.perf_counter() - began
    finally:
        transport.close()
    assert summary.stopped and summary.stop_kind == "caller" and summary.exit_code == 0
    assert 20 <= summary.cycles <= elapsed_s / 0.004 + 1
