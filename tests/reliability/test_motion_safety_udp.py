"""Motion safety over real UDP (issue #13): the bundled emulator as the robot, the service
holding the hole where the scene has it. A second robot on another port of the same address is
never answered and changes nothing for the first; a stop mid-tracking (what SIGTERM does)
brakes before Stop = 1; on the robot's side (its commanded RSol, from the trajectory CSV) the
camera step never changes by more than decel·τ² a cycle (plus RSol's 4-decimal rounding)."""

from __future__ import annotations

import asyncio
import collections
import csv
import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from fvs_rsi.pose import invert, matrix_to_rotvec, pose_to_matrix
from fvs_rsi.service.app import serve_in_background
from fvs_rsi.service.bundled import demo_settings, run_emulator
from fvs_rsi.service.runner import Service
from sim import paper_scenario
from sim.emulator import Emulator, EmulatorConfig

SETTINGS = demo_settings(realtime_priority=10)
# RSol has 4 decimals: each of the three poses a change of step is read from is off by
# < 0.09 µm at the TCP and < 1e-4° (0.14 µm swung on the 80 mm mount) -> < 1 µm in all.
RSOL_M = 1e-6
RSOL_RAD = math.radians(3e-4)


def robot_step_changes(trajectory: Path) -> tuple[float, float, int]:
    """Largest change (m, rad) of the robot's commanded camera step between consecutive
    cycles, judged against rest after a late cycle (HOLDON = 0: it stood still); cycles."""
    m = SETTINGS.camera.mount
    mount = m.matrix()
    names = ("x_mm", "y_mm", "z_mm", "a_deg", "b_deg", "c_deg")
    with trajectory.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    poses = []
    for row in rows:
        x, y, z, a, b, c = (float(row[f"rsol_{n}"]) for n in names)
        poses.append(pose_to_matrix(x * 1e-3, y * 1e-3, z * 1e-3, a, b, c) @ mount)
    steps = []
    for p0, p1 in itertools.pairwise(poses):
        rel = invert(p0) @ p1
        steps.append(np.concatenate((rel[:3, 3], matrix_to_rotvec(rel[:3, :3]))))
    # A row's RSol is the pose the cycle started from: the step after a late row is the one the
    # robot did not make (zero).
    late = [row["late"] == "1" for row in rows[:-1]]
    worst_m = worst_rad = 0.0
    prev = np.zeros(6)
    for step, is_late in zip(steps, late, strict=True):
        if not is_late:
            d = step - prev
            worst_m = max(worst_m, float(np.linalg.norm(d[:3])))
            worst_rad = max(worst_rad, float(np.linalg.norm(d[3:])))
        prev = step
    return worst_m, worst_rad, len(rows)


async def until(condition, service: Service, timeout_s: float = 30.0) -> None:
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    while not condition():
        core = service.core
        last = core.records[-1] if core.records else None
        assert loop.time() < deadline, (core.state, core.supervisor.reason, last, core.counters)
        await asyncio.sleep(0.01)


def speed_mm(service) -> float:
    records = service.core.records
    return math.hypot(*records[-1].korr[:3]) if records else 0.0


@pytest.mark.asyncio
async def test_second_robot_is_never_answered_and_a_stop_brakes(tmp_path: Path, figures) -> None:
    # The hole held where the scene has it (as ``fvs-rsi scan`` does): what is checked here is
    # the robot side, and a camera starved by a loaded VM would only add waiting.
    service = Service(SETTINGS, records=collections.deque())
    service.core.hold_hole(paper_scenario.hole_in_base())
    task = await serve_in_background(service)
    try:
        start = paper_scenario.FLANGE_START_MM_DEG
        (tmp_path / "a").mkdir()
        (tmp_path / "b").mkdir()

        first = asyncio.create_task(run_emulator(service, 8.0, tmp_path / "a", None, start))
        await until(lambda: len(service.core.records) >= 100, service)  # A owns the session
        robot_a = service.protocol.binding.owner if service.protocol else None
        # The second robot, in this process (a subprocess may take longer to start on a loaded
        # VM than the first robot's whole run), never answered, stops itself (RSITimeout).
        assert service.local_addr is not None
        second = Emulator(EmulatorConfig(cycles=375), service.local_addr)
        emu_b = dataclasses.asdict(await second.run())
        assert robot_a is not None and service.protocol.binding.owner == robot_a

        def tracking() -> bool:
            return service.core.state.value == "tracking" and speed_mm(service) > 0.1

        await until(tracking, service)
        await asyncio.sleep(0.3)
        service.core.request_stop("fvs-rsi shutting down")  # what SIGTERM starts
        code_a, emu_a = await first
    finally:
        service.stop()
        assert await task == 0
    totals = service.totals()
    # The second robot: not one answer; it times out (RSITimeout), as if the service were not
    # there; its packets never reached the core.
    assert emu_b["answered"] == 0 and emu_b["stop_kind"] == "rsi_timeout", emu_b
    assert totals["dropped_not_owner"] >= emu_b["cycles"] - 1
    assert totals["packets"] == emu_a["cycles"]
    # The first robot: stopped by the sensor after braking, never a jerk.
    assert code_a == 0 and emu_a["stop_kind"] == "sensor_stop", emu_a
    assert "fvs-rsi shutting down" in emu_a["stop_reason"]
    assert totals["hard_stops"] == 0 and totals["vetoed"] == 0
    worst_m, worst_rad, cycles = robot_step_changes(tmp_path / "a" / "emulator_trajectory.csv")
    tau = SETTINGS.control.cycle_s
    dv_m = SETTINGS.safety.decel * tau * tau
    dw_rad = math.radians(SETTINGS.safety.alpha_decel) * tau * tau
    assert worst_m <= dv_m + RSOL_M, worst_m
    assert worst_rad <= dw_rad + RSOL_RAD, worst_rad
    # It was moving at speed when the stop came (or the braking would prove nothing).
    braking = [r for r in service.core.records if r.state == "stopping" and any(r.korr)]
    assert len(braking) >= 10, len(braking)
    figures.update(
        scenario="second robot on another port of 127.0.0.1 + stop mid-tracking (UDP)",
        cycles=cycles,
        late=emu_a["late"],
        rejected=f"second robot: {emu_b['cycles']} packets, 0 answered, "
        f"{totals['dropped_not_owner']} dropped",
        max_step_change_um=round(worst_m * 1e6, 3),
        max_turn_change_deg=round(math.degrees(worst_rad), 5),
        braking_cycles=len(braking),
    )
