"""Hand–eye calibration from the hole itself: solve [camera.mount] from views of the hole.

Like ``scan --through-rsi``: a robot moves the camera over RSI, with the servo's limited steps,
through N poses around the hole (distances 0.45–0.9 m, tilts up to ±25° about two axes); at each
it waits until the robot is still, takes several frames and records the RIst and the detected
hole centre and axis. The mount (6 DOF) and the hole in BASE are then solved together by robust
least squares. By default the robot is the bundled KR 120 emulator in a calibration cell (the
camera truly at [vision.synthetic] mount, the service believing [camera.mount]); with
--robot-external the robot that connects to [rsi] host:port (the real cell). Writes
DIR/summary.json, DIR/mount.toml (a ready [camera.mount] table) and DIR/residuals.png. Exit 0 on a
good calibration, 1 when the residuals or the conditioning are too poor (it says which) or the
run ended early, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from rich.console import Console

from fvs_rsi.calibrate.poses import calibration_viewpoints
from fvs_rsi.calibrate.report import summary_dict, write_outputs
from fvs_rsi.calibrate.session import CalibrationRun, serve_calibration
from fvs_rsi.calibrate.solve import CalibrationInputError, solve_mount
from fvs_rsi.commands import CommandError
from fvs_rsi.commands.robot_args import (
    add_robot_arguments,
    check_robot_arguments,
    serve_robot_task,
)
from fvs_rsi.config import Settings, load_settings
from fvs_rsi.scan.grid import GridError, Viewpoint
from fvs_rsi.scan.workspace import TcpCheck, check_workspace, envelope_check

MAX_POSES = 200
MAX_FRAMES = 100


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="TOML config ([camera], [vision], ... apply)")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--poses", type=int, default=15, help="poses to visit (default 15)")
    parser.add_argument("--frames", type=int, default=5, help="frames per pose (default 5)")
    add_robot_arguments(parser)
    parser.add_argument("--no-plots", action="store_true", help="skip the residual plot")


def run(args: argparse.Namespace) -> int:
    if not 3 <= args.poses <= MAX_POSES:
        raise CommandError(f"--poses must be 3..{MAX_POSES} (got {args.poses})")
    if not 1 <= args.frames <= MAX_FRAMES:
        raise CommandError(f"--frames must be 1..{MAX_FRAMES} (got {args.frames})")
    check_robot_arguments(args)
    viewpoints = calibration_viewpoints(args.poses)
    start = truth = None
    checks: list[TcpCheck] = []
    if args.robot_external:
        settings = load_settings(args.config)
        mode = "external robot"
    else:
        from fvs_rsi.calibrate import bundled as cell  # the simulation only when it is used
        from sim.scan_cell import kr120_reach

        settings = cell.calibration_settings(args.config)
        truth = cell.true_mount(settings)
        start = cell.robot_start(settings, viewpoints[0])
        checks = [kr120_reach]  # the emulator's BASE is the arm's root, no tool
        _check_bundled_reach(settings, viewpoints, cell.true_hole(settings), truth, start, checks)
        mode = "bundled KR 120 emulator"
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CommandError(f"cannot create {args.out}: {exc.strerror}") from None
    console = Console(stderr=True)
    console.print(
        f"fvs-rsi calibrate: {args.poses} poses, {args.frames} frames each, {mode}", highlight=False
    )
    t0 = time.perf_counter()
    calibration_run = _serve(settings, viewpoints, args, start, checks, console)
    wall_s = round(time.perf_counter() - t0, 1)
    extra = {
        "poses": args.poses,
        "poses_reached": len(calibration_run.scan.results),
        "frames": calibration_run.frames,
        "left_out_moving": calibration_run.moving,
        "robot": mode,
        "problem": calibration_run.scan.problem,
        "emulator_exit_code": calibration_run.emulator_exit_code,
        "wall_time_s": wall_s,
    }
    try:
        cal = solve_mount(calibration_run.observations, settings.camera.mount.matrix())
    except CalibrationInputError as exc:
        summary = {"problems": [f"cannot solve: {exc}"], **extra}
        _write_json_only(args.out, summary)
        if calibration_run.scan.problem is not None:
            console.print(f"[red]the run ended early: {calibration_run.scan.problem}[/red]")
        console.print(f"[red]cannot solve: {exc}[/red]")
        return 1
    summary = summary_dict(cal, truth, **extra)
    if calibration_run.scan.problem is not None:
        summary["problems"].append(f"the run ended early: {calibration_run.scan.problem}")
    try:
        write_outputs(args.out, cal, summary, plots=not args.no_plots)
    except OSError as exc:
        raise CommandError(f"cannot write to {args.out}: {exc.strerror}") from None
    console.print_json(data=summary)
    for problem in summary["problems"]:
        console.print(f"[red]{problem}[/red]", highlight=False)
    if summary["problems"]:
        return 1
    console.print(f"The calibrated mount, for the config: {args.out / 'mount.toml'}")
    console.print(
        (args.out / "mount.toml").read_text(), highlight=False, markup=False, soft_wrap=True
    )
    return 0


def _check_bundled_reach(
    settings: Settings,
    viewpoints: list[Viewpoint],
    t_base_hole: np.ndarray,
    t_tcp_cam: np.ndarray,
    start: np.ndarray,
    checks: list[TcpCheck],
) -> None:
    """Before the emulator starts: every pose passes ``checks`` and lies within the POSCORR
    envelope around the start (for the true camera, which is what the robot carries)."""
    rsi = settings.rsi
    try:
        check_workspace(
            viewpoints,
            t_base_hole,
            t_tcp_cam,
            [*checks, envelope_check(start, rsi.poscorr, rsi.correction_frame)],
            (start @ t_tcp_cam)[:3, :3],
        )
    except GridError as exc:
        raise CommandError(str(exc)) from None


def _serve(
    settings: Settings,
    viewpoints: list[Viewpoint],
    args: argparse.Namespace,
    start: np.ndarray | None,
    checks: list[TcpCheck],
    console: Console,
) -> CalibrationRun:
    def show(done: int, total: int, text: str) -> None:
        console.print(f"pose {done}/{total}: {text}", highlight=False)

    return serve_robot_task(
        serve_calibration(
            settings, viewpoints, args.frames, args.out, start, args.log_format, show,
            args.connect_timeout, checks,
        ),
    )  # fmt: skip


def _write_json_only(out: Path, summary: dict[str, object]) -> None:
    try:
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    except OSError as exc:
        raise CommandError(f"cannot write to {out}: {exc.strerror}") from None
