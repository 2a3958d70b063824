"""Scan the viewpoints around the hole: from where does the camera identify it, how reliably?

The paper's section III.B, with its future work (the success rate per viewpoint): a grid of
camera poses relative to the hole ([scan]: distance d along the hole axis, offset l along its x
axis, rotations θ about the camera's y axis and φ about its x axis), N detection attempts at
each. Offline (the default): the synthetic D435 of [vision.synthetic] put at every viewpoint, no
robot. --through-rsi: a robot moves the camera there over RSI with the servo's limited
corrections: the bundled KR 120 emulator in the paper's scenario, or with --robot-external the
robot that connects to [rsi] host:port (the real cell, its camera per [vision]). Writes
DIR/scan.csv, DIR/summary.json, DIR/viewpoints.png and DIR/success_rate.png. Exit 0 with a
recommendation, 1 without one or when a through-RSI scan ended early, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from fvs_rsi.commands import CommandError
from fvs_rsi.commands.robot_args import (
    add_robot_arguments,
    check_robot_arguments,
    serve_robot_task,
)
from fvs_rsi.config import ScanConfig, Settings, load_settings
from fvs_rsi.pose import angle_between_deg, matrix_to_pose
from fvs_rsi.scan.attempts import ViewpointResult
from fvs_rsi.scan.grid import Grid, GridError, build_grid
from fvs_rsi.scan.offline import run_offline
from fvs_rsi.scan.plots import plot_scan
from fvs_rsi.scan.recommend import recommend
from fvs_rsi.scan.report import summary_dict, target_toml, write_csv, write_summary
from fvs_rsi.scan.serve import bundled_start, serve_scan
from fvs_rsi.scan.workspace import TcpCheck, check_workspace, envelope_check
from fvs_rsi.service.bundled import demo_settings
from fvs_rsi.service.safety_checks import UnsafeStart, check_serve_start
from sim.scan_cell import SyntheticViewpointCamera, kr120_reach

# flag -> [scan] key it overrides. Named like the keys (with their units): a bare --l would
# clash with the abbreviations of the top-level --log-* options.
_RANGE_FLAGS = {"d-m": "d_m", "l-m": "l_m", "theta-deg": "theta_deg", "phi-deg": "phi_deg"}
# The detector is CPU-bound: one process per core, at most two (the machine this targets).
MAX_PROCESSES = max(1, min(2, os.cpu_count() or 1))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="TOML config ([scan], [vision], ... apply)")
    parser.add_argument("--out", type=Path, default=Path("scan-out"), help="output folder")
    parser.add_argument("--frames", type=int, help="detection attempts per viewpoint ([scan])")
    for flag, key in _RANGE_FLAGS.items():
        unit = "m" if key.endswith("_m") else "deg"
        parser.add_argument(
            f"--{flag}",
            dest=key,
            metavar="MIN,MAX,STEP",
            help=f"range of {key.split('_')[0]}, {unit} (overrides [scan] {key})",
        )
    parser.add_argument("--min-success", type=float, help="success rate to recommend, 0..1")
    parser.add_argument(
        "--processes",
        type=int,
        default=MAX_PROCESSES,
        help=f"offline: worker processes, 1..{MAX_PROCESSES} (default {MAX_PROCESSES})",
    )
    parser.add_argument(
        "--through-rsi", action="store_true", help="move a robot over RSI to each viewpoint"
    )
    add_robot_arguments(parser, "--through-rsi: ")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots")


def scan_config(base: ScanConfig, args: argparse.Namespace) -> ScanConfig:
    """``[scan]`` with the command line's overrides, validated as the config file is."""
    values = base.model_dump()
    flag_of = {}
    for flag, key in _RANGE_FLAGS.items():
        text = getattr(args, key)
        if text is None:
            continue
        parts = text.split(",")
        try:
            triple = tuple(float(p) for p in parts)
        except ValueError:
            raise CommandError(f"--{flag}: not numbers: {text!r} (want MIN,MAX,STEP)") from None
        if len(triple) != 3 or not all(math.isfinite(v) for v in triple):
            raise CommandError(f"--{flag}: need three finite values MIN,MAX,STEP, got {text!r}")
        values[key] = triple
        flag_of[key] = f"--{flag}"
    for key in ("frames", "min_success"):
        if getattr(args, key) is not None:
            values[key] = getattr(args, key)
            flag_of[key] = "--" + key.replace("_", "-")
    try:
        return ScanConfig.model_validate(values)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        key = str(err["loc"][0]) if err["loc"] else ""
        msg = err["msg"].removeprefix("Value error, ")
        raise CommandError(f"{flag_of.get(key, 'scan.' + key)}: {msg}") from None


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.processes <= MAX_PROCESSES:
        raise CommandError(f"--processes must be 1..{MAX_PROCESSES}")
    if args.robot_external and not args.through_rsi:
        raise CommandError("--robot-external goes with --through-rsi")
    check_robot_arguments(args)
    bundled = args.through_rsi and not args.robot_external
    settings = demo_settings(args.config) if bundled else load_settings(args.config)
    scan = scan_config(settings.scan, args)
    try:
        grid = build_grid(scan)
    except GridError as exc:
        raise CommandError(str(exc)) from None
    console = Console(stderr=True)
    n = int(np.prod(grid.shape))
    start = None  # the bundled emulator's start pose
    if not args.through_rsi:
        mode = "offline, synthetic D435"
        _check_offline_workspace(settings, grid)
    elif bundled:
        mode = "through RSI, bundled emulator"
        truth = SyntheticViewpointCamera(settings.vision).t_base_hole()  # the paper's scene
        start = bundled_start(settings, grid, truth)
        _check_bundled_workspace(settings, grid, truth, start)
    else:
        mode = "through RSI, external robot"  # its workspace is checked once it has started
        try:
            check_serve_start(settings, with_vision=True)
        except UnsafeStart as exc:
            raise CommandError(str(exc)) from None
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CommandError(f"cannot create {args.out}: {exc.strerror}") from None
    console.print(
        f"fvs-rsi scan: {n} viewpoints ({' x '.join(map(str, grid.shape))}), "
        f"{scan.frames} attempts each, {mode}"
    )
    t0 = time.perf_counter()
    if args.through_rsi:
        results, info = _scan_through_rsi(settings, scan, grid, args, start, console)
    else:
        results = _scan_offline(settings, scan, grid, args.processes, console)
        info = {"processes": args.processes}
    wall_s = time.perf_counter() - t0
    complete = len(results) == n
    ordered = [results[i] for i in sorted(results)]
    rec = recommend(grid, ordered, scan.min_success) if complete else None
    summary = summary_dict(
        ordered,
        rec,
        scan.min_success,
        mode="through-rsi" if args.through_rsi else "offline",
        completed=complete,
        frames=scan.frames,
        min_quality=settings.vision.min_quality,
        grid={key: list(getattr(scan, key)) for key in _RANGE_FLAGS.values()},
        wall_time_s=round(wall_s, 2),
        **info,
    )
    try:
        write_csv(args.out / "scan.csv", ordered)
        write_summary(args.out / "summary.json", summary)
        if complete and not args.no_plots:
            title = "scan (through RSI)" if args.through_rsi else "scan (synthetic D435)"
            plot_scan(args.out, grid, ordered, rec, scan.min_success, title)
    except OSError as exc:
        raise CommandError(f"cannot write to {args.out}: {exc.strerror}") from None
    console.print_json(json.dumps(summary))
    snippet = target_toml(summary)
    if snippet is not None:
        console.print("To servo to the middle of the recommended ranges, put in the config:")
        console.print(snippet, highlight=False, markup=False, soft_wrap=True)
    return 0 if rec is not None else 1


# -- offline ------------------------------------------------------------------------------------
def _check_offline_workspace(settings: Settings, grid: Grid) -> None:
    """The synthetic cell's KR 120 (BASE = its root) must reach every viewpoint's TCP pose."""
    camera = SyntheticViewpointCamera(settings.vision)
    try:
        mount = settings.camera.mount.matrix()
        check_workspace(grid.viewpoints(), camera.t_base_hole(), mount, [kr120_reach])
    except GridError as exc:
        raise CommandError(str(exc)) from None


def _progress_bar(console: Console) -> Progress:
    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        refresh_per_second=2,  # it shares the process with the 4 ms RSI loop in --through-rsi
    )


def _scan_offline(
    settings: Settings, scan: ScanConfig, grid: Grid, processes: int, console: Console
) -> dict[int, ViewpointResult]:
    camera = SyntheticViewpointCamera(settings.vision)
    with _progress_bar(console) as progress:
        task = progress.add_task("viewpoints", total=int(np.prod(grid.shape)))
        results = run_offline(
            grid,
            camera,
            camera.t_base_hole(),
            scan.frames,
            settings.vision.min_quality,
            seed=settings.vision.synthetic.seed,
            processes=processes,
            on_result=lambda _i, _r: progress.advance(task),
        )
    return dict(enumerate(results))


# -- through RSI --------------------------------------------------------------------------------
def _scan_through_rsi(
    settings: Settings,
    scan: ScanConfig,
    grid: Grid,
    args: argparse.Namespace,
    start: np.ndarray | None,
    console: Console,
) -> tuple[dict[int, ViewpointResult], dict[str, Any]]:
    """``start``: the bundled emulator's start pose; None: an external robot."""
    bundled = start is not None
    truth = None
    if settings.vision.source == "synthetic":  # the synthetic camera renders this scene
        truth = SyntheticViewpointCamera(settings.vision).t_base_hole()
    checks: list[TcpCheck] = [kr120_reach] if bundled else []  # emulator: BASE = root, no tool
    with _progress_bar(console) as progress:
        task = progress.add_task("starting", total=int(np.prod(grid.shape)))

        def show(done: int, total: int, text: str) -> None:
            progress.update(task, completed=done, total=total, description=text)

        outcome = serve_robot_task(
            serve_scan(
                settings, grid, scan, args.out, start, args.log_format, show,
                args.connect_timeout, checks, truth,
            ),
        )  # fmt: skip
    result, service, emulator_code = outcome
    totals = service.totals()
    info: dict[str, Any] = {
        "problem": result.problem,
        "robot": "bundled emulator" if bundled else "external",
        "settle_s": _spread(result.settle_s),
        "arrival_error_mm": _spread([e[0] for e in result.arrival_errors]),
        "arrival_error_deg": _spread([e[1] for e in result.arrival_errors]),
        "max_camera_step_mm": totals["max_step_mm"],
        "max_camera_step_deg": totals["max_step_deg"],
        "v_max_step_mm": settings.control.v_max * settings.control.cycle_s * 1e3,
        "w_max_step_deg": settings.control.w_max * settings.control.cycle_s,
        "vetoed": totals["vetoed"],
        "envelope_stops": totals["envelope_stops"],
    }
    if result.t_base_hole is not None:
        pose = map(_r4, matrix_to_pose(result.t_base_hole))
        info["hole_in_base"] = dict(zip(("x", "y", "z", "a", "b", "c"), pose, strict=True))
        if truth is not None:
            error_m = float(np.linalg.norm(result.t_base_hole[:3, 3] - truth[:3, 3]))
            info["hole_localisation_error_mm"] = round(error_m * 1e3, 2)
            axis_deg = angle_between_deg(result.t_base_hole[:3, 2], truth[:3, 2])
            info["hole_localisation_error_deg"] = round(axis_deg, 3)
    if bundled:
        info["emulator_exit_code"] = emulator_code
        path = args.out / "emulator_summary.json"
        if path.is_file():
            emu = json.loads(path.read_text())
            info["emulator_max_flange_step_mm"] = emu.get("max_step_mm")
            info["emulator_max_flange_step_deg"] = emu.get("max_step_deg")
            info["emulator_late_packets"] = emu.get("late")
    if result.problem is not None:
        console.print(f"[red]the scan ended early: {result.problem}[/red]")
    return result.results, info


def _check_bundled_workspace(
    settings: Settings, grid: Grid, t_base_hole: np.ndarray, start: np.ndarray
) -> None:
    """Before the emulator starts: the arm's reach and the POSCORR envelope around the start."""
    rsi = settings.rsi
    mount = settings.camera.mount.matrix()
    try:
        check_workspace(
            grid.viewpoints(),
            t_base_hole,
            mount,
            [kr120_reach, envelope_check(start, rsi.poscorr, rsi.correction_frame)],
            (start @ mount)[:3, :3],
        )
    except GridError as exc:
        raise CommandError(str(exc)) from None


def _spread(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    return {"median": round(float(np.median(values)), 2), "max": round(max(values), 2)}


def _r4(v: float) -> float:
    return round(v, 4) + 0.0
