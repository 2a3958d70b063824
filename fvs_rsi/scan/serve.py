"""The scan through RSI as one run: the Service with the scan driving it (through_rsi.py) and,
for the bundled robot, the KR 120 emulator started at the grid's middle viewpoint.
"""

from __future__ import annotations

import asyncio
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from fvs_rsi.config import ScanConfig, Settings
from fvs_rsi.logs import LogFormat
from fvs_rsi.pose import invert, matrix_to_pose
from fvs_rsi.scan.grid import Grid, Viewpoint
from fvs_rsi.scan.through_rsi import (
    AttemptCallback,
    ObservationTap,
    ProgressCallback,
    Route,
    RsiScanner,
    RsiScanResult,
)
from fvs_rsi.scan.workspace import TcpCheck
from fvs_rsi.service.app import make_vision, serve_in_background
from fvs_rsi.service.bundled import emulator_command
from fvs_rsi.service.runner import Service

__all__ = ["bundled_start", "serve_scan"]

_EMULATOR_EXIT_WAIT_S = 5.0


def bundled_start(settings: Settings, grid: Grid, t_base_hole: np.ndarray) -> np.ndarray:
    """Where the bundled emulator starts (T_base_tcp): the camera at the grid's middle
    viewpoint, as a user would jog a real robot to look at the hole before a scan. The moves
    then reach half the grid's span each way, not all of it, from the start (the POSCORR
    envelope around the start is checked before the emulator starts)."""
    middle = Viewpoint(*(values[(len(values) - 1) // 2] for values in grid.axes))
    return t_base_hole @ middle.t_hole_cam() @ invert(settings.camera.mount.matrix())


def _emulator_command(
    settings: Settings, port: int, budget_s: float, out: Path, start: np.ndarray
) -> list[str]:
    """The demo's emulator command line, started at ``start`` instead of the paper's pose."""
    x, y, z, a, b, c = matrix_to_pose(start)
    start_arg = "--start=" + ",".join(f"{v:.4f}" for v in (x * 1e3, y * 1e3, z * 1e3, a, b, c))
    priority = settings.rsi.realtime_priority
    # As the demo does: the robot's clock above the service (SCHED_FIFO where permitted).
    extra = ("--realtime-priority", str(priority + 10)) if priority > 0 else ()
    cmd = emulator_command(
        port, budget_s, out, settings.control.cycle_s, settings.rsi.correction_frame,
        extra_args=extra,
    )  # fmt: skip
    return [start_arg if arg.startswith("--start=") else arg for arg in cmd]


async def serve_scan(
    settings: Settings,
    grid: Route,
    scan: ScanConfig,
    out: Path,
    robot_start: np.ndarray | None,
    log_format: LogFormat,
    on_progress: ProgressCallback | None,
    connect_timeout_s: float,
    checks: Sequence[TcpCheck],
    truth: np.ndarray | None,
    on_attempt: AttemptCallback | None = None,
) -> tuple[RsiScanResult, Service, int | None]:
    """Serve RSI with the scan driving the service. ``robot_start``: start the bundled emulator
    there (T_base_tcp, a subprocess on loopback); None: wait for an external robot."""
    tap = ObservationTap(make_vision(settings, log_format))
    service = Service(settings, vision=tap)
    scanner = RsiScanner(
        service,
        tap,
        grid,
        scan,
        checks,
        truth,
        connect_timeout_s,
        on_progress=on_progress,
        on_attempt=on_attempt,
    )
    serve_task = await serve_in_background(service)  # OSError if it cannot (the port, ...)
    emulator = None
    log_file = None
    try:
        if robot_start is not None:
            assert service.local_addr is not None
            n = int(np.prod(grid.shape))
            budget_s = connect_timeout_s + 60.0 + n * (scan.settle_timeout_s + 10.0)
            cmd = _emulator_command(settings, service.local_addr[1], budget_s, out, robot_start)
            log_file = (out / "emulator.log").open("wb")
            emulator = await asyncio.create_subprocess_exec(*cmd, stdout=log_file, stderr=log_file)
        result = await scanner.run()
    finally:
        service.stop()  # Stop = 1 to the robot for [safety] stop_cycles, then close
        await serve_task
        if emulator is not None:
            try:
                await asyncio.wait_for(emulator.wait(), _EMULATOR_EXIT_WAIT_S)
            except TimeoutError:
                emulator.kill()
                await emulator.wait()
        if log_file is not None:
            log_file.close()
    return result, service, (emulator.returncode if emulator is not None else None)
