"""The bundled robot: the paper's scenario served to the KR 120 emulator (sim), a subprocess
talking real RSI over UDP on loopback. ``fvs-rsi demo`` and ``fvs-rsi scan --through-rsi``
run it; so do the reliability tests and the service benchmark.
"""

from __future__ import annotations

import asyncio
import collections
import json
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fvs_rsi.analysis.mount_error import believed_hole_error
from fvs_rsi.analysis.run_metrics import convergence_summary
from fvs_rsi.analysis.trajectory_io import Trajectory, camera_steps
from fvs_rsi.config import RsiConfig, Settings, load_settings
from fvs_rsi.control.features import desired_transform
from fvs_rsi.logs import LogFormat
from fvs_rsi.pose import invert, pose_to_matrix, rotation_angle_deg
from fvs_rsi.service.app import make_service, serve_in_background
from fvs_rsi.service.events import CycleRecord
from fvs_rsi.service.runner import Service
from sim import paper_scenario

__all__ = [
    "DemoRun",
    "demo_settings",
    "emulator_command",
    "judge",
    "on_loopback",
    "run_demo",
    "run_emulator",
]


def demo_settings(
    config: Path | None = None,
    fusion: str | None = None,
    fps: int | None = None,
    realtime_priority: int = 0,
) -> Settings:
    """The config (``[control]``, ``[target]``, ``[safety]``, ``[vision]`` tuning apply) placed in
    the paper's scenario: loopback, the scenario's mount and hole, the synthetic camera. With
    ``[vision.synthetic] mount`` set, that is the camera's true mount (the robot starts where
    that camera sees the paper's start) and the service believes the file's ``[camera.mount]``:
    a calibration error."""
    base = load_settings(config)
    true_mount = base.vision.synthetic.mount
    believed = paper_scenario.CAMERA_MOUNT if true_mount is None else base.camera.mount
    true_mount = believed if true_mount is None else true_mount
    vision = base.vision.model_copy(
        update={
            "source": "synthetic",
            **({"fusion": fusion} if fusion else {}),
            **({"fps": fps} if fps else {}),
            "synthetic": base.vision.synthetic.model_copy(
                update={"hole": paper_scenario.hole_pose_config(), "mount": true_mount}
            ),
        }
    )
    return base.model_copy(
        update={
            "rsi": on_loopback(base.rsi, realtime_priority),
            "camera": base.camera.model_copy(update={"mount": believed}),
            "vision": vision,
        }
    )


def on_loopback(rsi: RsiConfig, realtime_priority: int) -> RsiConfig:
    """``[rsi]`` for the bundled robot: loopback, any free port, only 127.0.0.1 answered."""
    return rsi.model_copy(
        update={
            "host": "127.0.0.1",
            "port": 0,
            "allowed_robots": ["127.0.0.1"],
            "realtime_priority": realtime_priority,
        }
    )


def emulator_command(
    port: int,
    duration_s: float,
    out: Path,
    cycle_s: float,
    frame: str,
    start_mm_deg: Sequence[float] = paper_scenario.FLANGE_START_MM_DEG,
    extra_args: Sequence[str] = (),
) -> list[str]:
    """The bundled emulator's command line; ``extra_args`` go last (e.g. its fault options)."""
    start = ",".join(f"{v:g}" for v in start_mm_deg)
    return [
        sys.executable,
        "-m",
        "sim",
        "--sensor",
        f"127.0.0.1:{port}",
        f"--start={start}",
        "--frame",
        frame,
        "--cycle-ms",
        f"{cycle_s * 1e3:g}",
        "--duration",
        f"{duration_s:g}",
        "--summary",
        str(out / "emulator_summary.json"),
        "--trajectory",
        str(out / "emulator_trajectory.csv"),
        *extra_args,
    ]


@dataclass
class DemoRun:
    service: Service
    emulator_exit_code: int | None
    emulator_summary: dict[str, Any]
    records: collections.deque[CycleRecord]  # the service's, one per cycle


async def run_demo(
    settings: Settings,
    duration_s: float,
    out: Path,
    log_format: LogFormat = "json",
    on_progress: Callable[[Service, float], None] | None = None,
    emulator_args: Sequence[str] = (),
    record: Path | None = None,
    prepare: Callable[[Service], None] | None = None,
) -> DemoRun:
    """Serve the bundled emulator (a subprocess) for ``duration_s`` of robot time, in this
    process's running event loop, with the synthetic camera in its worker process; ``record``:
    also record the run there (*.mcap or *.csv, as ``serve --record``); ``prepare``: called with
    the service before it serves (e.g. to inject a camera outage)."""
    keep = int(duration_s / settings.control.cycle_s) + 2000
    records: collections.deque[CycleRecord] = collections.deque(maxlen=keep)
    service = make_service(settings, record, True, log_format, records)
    if prepare is not None:
        prepare(service)
    serve_task = await serve_in_background(service)
    true_mount = (settings.vision.synthetic.mount or settings.camera.mount).matrix()
    start = paper_scenario.flange_start_mm_deg(true_mount)
    try:
        code, emu = await run_emulator(
            service, duration_s, out, on_progress, start, extra_args=emulator_args
        )
    finally:
        service.stop()
        await serve_task
    return DemoRun(service, code, emu, records)


async def run_emulator(
    service: Service,
    duration_s: float,
    out: Path,
    on_progress: Callable[[Service, float], None] | None = None,
    start_mm_deg: Sequence[float] = paper_scenario.FLANGE_START_MM_DEG,
    extra_args: Sequence[str] = (),
) -> tuple[int | None, dict[str, Any]]:
    """One session of the bundled emulator (a subprocess) against the running ``service``
    (ready, so its port is known): the emulator's exit code and its summary ({} if none)."""
    assert service.local_addr is not None
    priority = service.settings.rsi.realtime_priority
    if priority > 0:
        # The robot's clock above the service: its send deadlines are what is being measured.
        extra_args = ("--realtime-priority", str(priority + 10), *extra_args)
    cmd = emulator_command(
        service.local_addr[1],
        duration_s,
        out,
        service.settings.control.cycle_s,
        service.settings.rsi.correction_frame,
        start_mm_deg,
        extra_args,
    )
    with (out / "emulator.log").open("wb") as log_file:
        emulator = await asyncio.create_subprocess_exec(*cmd, stdout=log_file, stderr=log_file)
        t0 = time.monotonic()
        try:
            while emulator.returncode is None:
                try:
                    await asyncio.wait_for(emulator.wait(), 1.0)
                except TimeoutError:
                    if on_progress is not None:
                        on_progress(service, time.monotonic() - t0)
        finally:
            if emulator.returncode is None:
                emulator.kill()
                await emulator.wait()
    summary_path = out / "emulator_summary.json"
    emu = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    return emulator.returncode, emu


def judge(settings: Settings, demo: DemoRun) -> tuple[dict[str, Any], Trajectory]:
    """The run against the simulator's ground truth: the hole where the scene put it, the camera
    where the robot's reported RIst and the true mount put it, every cycle from the first one
    the servo tracked (the time axis starts there, as the paper's does when its VS starts)."""
    records = list(demo.records)
    start = next((i for i, r in enumerate(records) if r.state == "tracking"), len(records))
    records = records[start:]
    true_mount = settings.vision.synthetic.mount or settings.camera.mount
    mount = true_mount.matrix()
    t_base_hole = paper_scenario.hole_in_base()
    t0 = records[0].t_s if records else 0.0
    times = np.array([r.t_s - t0 for r in records])
    t_cam_holes = []
    for r in records:
        x, y, z, a, b, c = r.rist
        t_base_tcp = pose_to_matrix(x * 1e-3, y * 1e-3, z * 1e-3, a, b, c)
        t_cam_holes.append(invert(t_base_tcp @ mount) @ t_base_hole)
    errors = np.array([r.error if r.error else (np.nan,) * 5 for r in records]).reshape(-1, 5)
    t_des = desired_transform(settings.target)
    traj = Trajectory.from_poses(times, t_cam_holes, errors, camera_steps(t_cam_holes), t_des)
    summary = convergence_summary(
        traj.t_s, traj.position_error_mm, traj.axis_error_deg, traj.step_mm, traj.step_deg
    )
    emu = demo.emulator_summary
    believed = settings.camera.mount.matrix()
    error = invert(believed) @ mount  # believed → true camera
    # With a wrong mount the servo still brings the camera to the goal (it closes the loop on
    # the camera's view), but the hole's place in BASE, and so the tool's, is off.
    hole_error = believed_hole_error(t_cam_holes[-1], believed, mount) if records else (None, None)
    summary.update(
        {
            "cycles": emu.get("cycles"),
            "late_packets": emu.get("late"),
            "rtt_us": emu.get("rtt_us"),
            "emulator_exit_code": demo.emulator_exit_code,
            "emulator_stop_reason": emu.get("stop_reason"),
            "emulator_max_flange_step_mm": emu.get("max_step_mm"),
            "emulator_max_flange_step_deg": emu.get("max_step_deg"),
            "servo_started_after_s": round(start * settings.control.cycle_s, 3),
            "fusion": settings.vision.fusion,
            "camera_fps": settings.vision.fps,
            "service": demo.service.totals(),
            "mount_error_mm": round(float(np.linalg.norm(error[:3, 3])) * 1e3, 3),
            "mount_error_deg": round(rotation_angle_deg(error[:3, :3]), 3),
            "hole_in_base_error_mm": _rounded(hole_error[0]),
            "hole_in_base_error_deg": _rounded(hole_error[1]),
        }
    )
    return summary, traj


def _rounded(value: float | None) -> float | None:
    return None if value is None else round(value, 3)
