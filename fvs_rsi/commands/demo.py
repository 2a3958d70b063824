"""Run the paper's experiment end to end on this machine: emulator, service and synthetic camera.

The bundled KR 120 emulator runs in its own process and talks real RSI over UDP on loopback to
the service running here (uvloop), whose synthetic D435 worker renders each depth frame from the
RIst the robot reported, detects the hole and hands the pose back. The start is the paper's
(hole at 0.11, 0.005, 0.9 m, b = 8°, c = 27° in the camera frame), the goal [target].
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import uvloop
from rich.console import Console

from fvs_rsi.commands import CommandError
from fvs_rsi.commands.serve import make_service
from fvs_rsi.config import Settings, load_settings
from fvs_rsi.control.features import desired_transform
from fvs_rsi.plots import plot_run
from fvs_rsi.pose import invert, pose_to_matrix
from fvs_rsi.run_metrics import convergence_summary
from fvs_rsi.service.runner import Service
from fvs_rsi.trajectory_io import Trajectory, camera_steps, write_trajectory_csv
from sim import paper_scenario


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="TOML config ([control], [target], ... apply)")
    parser.add_argument("--out", type=Path, default=Path("demo-out"), help="output folder")
    parser.add_argument("--duration", type=float, default=40.0, help="robot time to run, s")
    parser.add_argument(
        "--fusion", choices=("base", "camera"), help="override [vision] fusion for this run"
    )
    parser.add_argument("--fps", type=int, choices=(15, 30, 60, 90), help="camera frame rate")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots")


def demo_settings(args: argparse.Namespace) -> Settings:
    base = load_settings(args.config)
    vision = base.vision.model_copy(
        update={
            "source": "synthetic",
            **({"fusion": args.fusion} if args.fusion else {}),
            **({"fps": args.fps} if args.fps else {}),
            "synthetic": base.vision.synthetic.model_copy(
                update={"hole": paper_scenario.hole_pose_config()}
            ),
        }
    )
    return base.model_copy(
        update={
            "rsi": base.rsi.model_copy(
                update={"host": "127.0.0.1", "port": 0, "allowed_robots": ["127.0.0.1"]}
            ),
            "camera": base.camera.model_copy(update={"mount": paper_scenario.CAMERA_MOUNT}),
            "vision": vision,
        }
    )


def emulator_command(
    port: int, duration_s: float, out: Path, cycle_s: float, frame: str
) -> list[str]:
    start = ",".join(f"{v:g}" for v in paper_scenario.FLANGE_START_MM_DEG)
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
    ]


async def _run(settings: Settings, args: argparse.Namespace, console: Console) -> dict[str, Any]:
    service = make_service(settings, None, True, args.log_format)
    n_cycles = int(args.duration / settings.control.cycle_s) + 2000
    service.core.records = collections.deque(maxlen=n_cycles)
    serve_task = asyncio.create_task(service.run())
    await service.ready.wait()
    assert service.local_addr is not None
    # Give the camera worker its first frame's worth of time before the robot starts moving.
    await asyncio.sleep(0.2)
    cmd = emulator_command(
        service.local_addr[1],
        args.duration,
        args.out,
        settings.control.cycle_s,
        settings.rsi.correction_frame,
    )
    emulator = await asyncio.create_subprocess_exec(
        *cmd, stdout=subprocess.DEVNULL, stderr=asyncio.subprocess.PIPE
    )
    t0 = time.monotonic()
    try:
        while emulator.returncode is None:
            try:
                await asyncio.wait_for(emulator.wait(), 1.0)
            except TimeoutError:
                _progress(console, service, time.monotonic() - t0, args.duration)
        stderr = (await emulator.stderr.read()).decode(errors="replace") if emulator.stderr else ""
    finally:
        service.stop()
        await serve_task
    return {"returncode": emulator.returncode, "stderr": stderr, "service": service}


def _progress(console: Console, service: Service, elapsed_s: float, duration_s: float) -> None:
    err = service.core.last_error_norm
    delay = service.core.session.last_delay
    console.print(
        f"t = {elapsed_s:5.1f} / {duration_s:g} s   |e| = "
        f"{'   -   ' if err is None else f'{err * 1e3:7.2f}'} mm   robot late count = "
        f"{delay if delay is not None else '-'}   state = {service.core.state.value}",
        highlight=False,
    )


def run(args: argparse.Namespace) -> int:
    if args.duration <= 0:
        raise CommandError("--duration must be > 0")
    settings = demo_settings(args)
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CommandError(f"cannot create {args.out}: {exc.strerror}") from None
    console = Console(stderr=True)
    console.print(f"fvs-rsi demo: the paper's experiment for {args.duration:g} s of robot time")
    with asyncio.Runner(loop_factory=uvloop.new_event_loop) as runner:
        result = runner.run(_run(settings, args, console))
    service: Service = result["service"]
    emu_path = args.out / "emulator_summary.json"
    emu = json.loads(emu_path.read_text()) if emu_path.is_file() else {}
    if result["returncode"] not in (0,) or not emu:
        console.print(
            f"[red]emulator ended with code {result['returncode']}[/red]\n{result['stderr']}"
        )
    summary = _write_outputs(settings, service, emu, args)
    console.print_json(json.dumps(summary))
    return 0 if summary["converged"] and result["returncode"] == 0 else 1


def _write_outputs(
    settings: Settings, service: Service, emu: dict[str, Any], args: argparse.Namespace
) -> dict[str, Any]:
    """Judge the run against the simulator's ground truth: the hole where the scene put it, the
    camera where the robot's reported RIst and the mount put it, every cycle."""
    records = list(service.core.records or ())
    t_base_hole = paper_scenario.hole_in_base()
    mount = paper_scenario.mount_matrix()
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
    summary.update(
        {
            "cycles": emu.get("cycles"),
            "late_packets": emu.get("late"),
            "rtt_us": emu.get("rtt_us"),
            "emulator_stopped": emu.get("stopped"),
            "emulator_stop_reason": emu.get("stop_reason"),
            "service": service.totals(),
            "fusion": settings.vision.fusion,
            "camera_fps": settings.vision.fps,
        }
    )
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_trajectory_csv(args.out / "trajectory.csv", traj)
    if not args.no_plots:
        plot_run(args.out, traj, t_des, "demo: KR 120 emulator + synthetic D435")
    return summary
