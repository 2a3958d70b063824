"""The service restarted mid-run, as the robot sees it.

A crash (SIGKILL: no Stop = 1, no goodbye) leaves the robot without answers: its late count
climbs by one a cycle and at the ETHERNET Timeout (100 cycles, 0.4 s) RSI stops with KSS29002
RSITimeout. A new ``fvs-rsi serve`` takes longer than that to come up (a Python process, the
camera worker), so the program stops; once RSI is started again, the new service serves the new
session from rest. A clean stop (SIGTERM, e.g. ``docker stop``) answers Stop = 1 first, so the
robot leaves RSI_MOVECORR without an error.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fvs_rsi.service.bundled import demo_settings, emulator_command
from sim import paper_scenario
from tests.helpers import free_udp_port
from tests.reliability import checks
from tests.reliability.serve_process import ServeProcess, write_paper_config

SETTINGS = demo_settings()
PRIORITY = 10  # SCHED_FIFO for the service, where permitted (root here and in CI)


async def start_emulator(
    port: int, out: Path, seconds: float, start: tuple[float, ...]
) -> asyncio.subprocess.Process:
    out.mkdir(parents=True, exist_ok=True)
    # The robot's clock at SCHED_FIFO 20, above the service's 10 (where permitted), as a cell.
    extra = ("--realtime-priority", str(PRIORITY + 10))
    cmd = emulator_command(port, seconds, out, SETTINGS.control.cycle_s, "base", start, extra)
    with (out / "emulator.log").open("wb") as log:  # the child keeps its own copy
        return await asyncio.create_subprocess_exec(*cmd, stdout=log, stderr=log)


def tracking(events: list[dict[str, Any]]) -> bool:
    """The service's log shows the servo tracking."""
    return any(e.get("state") == "tracking" for e in events)


def summaries_beyond(events: list[dict[str, Any]]) -> Callable[[list[dict[str, Any]]], bool]:
    """One more once-a-second summary than ``events`` hold now: a second has gone by."""
    seen = sum(e.get("event") == "summary" for e in events)
    return lambda now: sum(e.get("event") == "summary" for e in now) > seen


def summary(out: Path) -> dict:
    return json.loads((out / "emulator_summary.json").read_text())


def children_of(pid: int) -> list[int]:
    """PIDs whose parent is ``pid`` (the service's vision worker, ...)."""
    children = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            if ppid == pid:
                children.append(int(entry.name))
    return children


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.asyncio
async def test_service_killed_and_restarted_mid_run(tmp_path: Path, figures) -> None:
    port = free_udp_port()
    config = write_paper_config(tmp_path / "cell.toml", port, f"realtime_priority = {PRIORITY}")
    first = ServeProcess(config)
    second = ServeProcess(config)
    try:
        await first.start()
        await first.wait_for("serving")
        await first.wait_for("vision worker started")
        workers = children_of(first.pid)
        start1 = paper_scenario.FLANGE_START_MM_DEG
        emu1 = await start_emulator(port, tmp_path / "session0", 8.0, start1)
        # Let the servo get going, then crash the service.
        with contextlib.suppress(TimeoutError):  # at most 30 s: a slow camera may not get there
            await first.wait_until(tracking, 30)
        await first.wait_until(summaries_beyond(first.events))
        t_kill = time.monotonic()
        os.kill(first.pid, signal.SIGKILL)
        await second.start()
        await second.wait_for("serving")
        t_back = time.monotonic()
        code1 = await asyncio.wait_for(emu1.wait(), 30)
        s1 = summary(tmp_path / "session0")
        # Its camera worker went with it (it watches its parent), or it would hold the camera.
        deadline = time.monotonic() + 5
        while any(alive(w) for w in workers) and time.monotonic() < deadline:
            await asyncio.sleep(0.1)
        assert workers and not any(alive(w) for w in workers)

        # The robot: answers stopped, 100 late cycles in a row, KSS29002 RSITimeout.
        assert code1 == 3 and s1["stop_kind"] == "rsi_timeout", s1
        assert s1["max_consecutive_late"] == s1["setup"]["timeout_budget"]
        checks.assert_emulator_within_limits(s1, SETTINGS)
        assert t_back - t_kill > s1["setup"]["timeout_budget"] * SETTINGS.control.cycle_s

        # RSI started again from where the robot stopped: the new service serves it.
        await second.wait_for("vision worker started")
        start2 = tuple(s1["final_pose"])
        emu2 = await start_emulator(port, tmp_path / "session1", 6.0, start2)
        with contextlib.suppress(TimeoutError):  # a second of tracking, then a clean stop
            await second.wait_until(tracking, 4.0)  # (before emu2's 6 s are over)
        await second.wait_until(summaries_beyond(second.events))
        second.proc.send_signal(signal.SIGTERM)  # a clean stop: Stop = 1, then exit 0
        code2 = await asyncio.wait_for(emu2.wait(), 30)
        assert await second.finish() == 0
        s2 = summary(tmp_path / "session1")
        assert code2 == 0 and s2["stop_kind"] == "sensor_stop", s2
        assert "fvs-rsi shutting down" in s2["stop_reason"]
        checks.assert_emulator_within_limits(s2, SETTINGS)
        robot2 = checks.robot_side(tmp_path / "session1" / "emulator_trajectory.csv", SETTINGS)
        checks.assert_robot_never_jumps_up(robot2.camera_mm, SETTINGS)
        err = robot2.error_mm
        moving = np.flatnonzero(robot2.camera_mm > 0.0)
        assert moving.size > 100  # the new session tracked, from rest
        assert err[-1] < err[moving[0]] - 10.0  # and closed in on the goal
        stopped = [e for e in second.events if e.get("event") == "stopped"][-1]
        assert stopped["sessions"] == 1 and stopped["vetoed"] == 0
        figures.update(
            scenario="service killed (SIGKILL) and restarted; 2nd session stopped by SIGTERM",
            cycles=s1["cycles"] + s2["cycles"],
            late=s1["late"] + s2["late"],
            rejected=f"session 1: {s1['max_consecutive_late']} late in a row, then "
            f"{s1['stop_kind']}; session 2: {s2['stop_kind']} (Stop = 1)",
            restart_s=round(t_back - t_kill, 2),
            rsi_timeout_after_s=round(s1["setup"]["timeout_budget"] * SETTINGS.control.cycle_s, 3),
            max_step_mm=max(s1["max_step_mm"], s2["max_step_mm"]),
            max_step_deg=max(s1["max_step_deg"], s2["max_step_deg"]),
            robot_growth_um=round(float(np.diff(robot2.camera_mm).max()) * 1e3, 2),
            tracking_after_s=round(float(moving[0]) * SETTINGS.control.cycle_s, 2),
            error_mm=(round(float(err[moving[0]]), 1), round(float(err[-1]), 1)),
        )
    finally:
        await first.close()
        await second.close()
