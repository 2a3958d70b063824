"""The real loop on loopback, as ``fvs-rsi demo`` wires it: the bundled emulator in its own
process (with its fault options), the service in this process on uvloop, the synthetic D435 in
the vision worker process. One service can serve several emulator sessions in a row (a robot
that restarts RSI), each from where the previous one left the robot if asked.
"""

from __future__ import annotations

import asyncio
import collections
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fvs_rsi.config import Settings
from fvs_rsi.service.app import make_service, serve_in_background
from fvs_rsi.service.bundled import run_emulator
from fvs_rsi.service.events import CycleRecord
from fvs_rsi.service.runner import Service
from sim import paper_scenario

CAMERA_READY_TIMEOUT_S = 60.0  # spawning the worker and librealsense on a loaded 2-core box


@dataclass(frozen=True)
class Session:
    duration_s: float
    emulator_args: tuple[str, ...] = ()
    from_previous_pose: bool = False  # start where the previous session left the robot


@dataclass
class SessionResult:
    exit_code: int | None
    emu: dict[str, Any]
    first_record: int  # index in the service's records of this session's first answer


@dataclass
class UdpRun:
    service: Service
    sessions: list[SessionResult]
    exit_code: int  # Service.run()'s

    @property
    def records(self) -> list:
        return list(self.service.core.records or ())

    @property
    def totals(self) -> dict[str, Any]:
        return self.service.totals()


async def run_sessions(
    settings: Settings,
    out: Path,
    sessions: Sequence[Session],
    on_progress: Callable[[Service, float], None] | None = None,
) -> UdpRun:
    records: collections.deque[CycleRecord] = collections.deque()
    service = make_service(settings, None, True, "json", records)
    serve_task = await serve_in_background(service)
    results: list[SessionResult] = []
    try:
        await camera_ready(service)
        start = paper_scenario.FLANGE_START_MM_DEG
        for i, session in enumerate(sessions):
            folder = out / f"session{i}"
            folder.mkdir(parents=True, exist_ok=True)
            if session.from_previous_pose and results:
                start = tuple(results[-1].emu["final_pose"])
            first = len(records)
            code, emu = await run_emulator(
                service, session.duration_s, folder, on_progress, start, session.emulator_args
            )
            results.append(SessionResult(code, emu, first))
    finally:
        service.stop()
        exit_code = await serve_task
    return UdpRun(service, results, exit_code)


async def camera_ready(service: Service) -> None:
    """Wait until the vision worker renders and detects: shown the robot's start pose, it
    hands back an observation (taken here, before any robot talks to the service)."""
    vision = service.vision
    assert vision is not None
    t_base_tcp = paper_scenario.flange_start_matrix()
    deadline = time.monotonic() + CAMERA_READY_TIMEOUT_S
    while time.monotonic() < deadline:
        vision.publish_tcp_pose(time.monotonic(), t_base_tcp)
        if vision.poll() is not None:
            return
        await asyncio.sleep(0.01)
    raise AssertionError(f"the vision worker gave no observation: {vision.error}")


def cycle_of(ipoc: str, emu: dict[str, Any]) -> int:
    """The emulator cycle an IPOC belongs to (it counts ipoc_start + k·ipoc_step)."""
    setup = emu["setup"]
    return (int(ipoc) - setup["ipoc_start"]) // setup["ipoc_step"]


def time_of_cycle(run: UdpRun, session: int, cycle: int) -> float:
    """The service's receive time (monotonic s) of the session's answered packet nearest to
    ``cycle`` (at or after it)."""
    res = run.sessions[session]
    records = run.records
    end = run.sessions[session + 1].first_record if session + 1 < len(run.sessions) else None
    for r in records[res.first_record : end]:
        if cycle_of(r.ipoc, res.emu) >= cycle:
            return r.t_s
    raise AssertionError(f"no answered cycle at or after {cycle}")


def session_slice(run: UdpRun, session: int) -> slice:
    end = run.sessions[session + 1].first_record if session + 1 < len(run.sessions) else None
    return slice(run.sessions[session].first_record, end)


def strictly_increasing(ipocs: Sequence[str]) -> bool:
    values = np.array([int(v) for v in ipocs], dtype=np.int64)
    return bool(np.all(np.diff(values) > 0))
