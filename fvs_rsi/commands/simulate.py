"""Reproduce the paper's experiment offline: the servo on an ideal robot and ideal camera.

No UDP, no camera, no emulator: the loop is closed in-process (fvs_rsi/analysis/ideal_loop.py), the
camera moving exactly by the commanded step each cycle, for --duration seconds of robot time (about
2 s of wall time for the paper's 40 s). [control], [target], [camera.mount] and [rsi]
correction_frame come from the config (defaults: the paper's). Writes DIR/trajectory.csv,
DIR/summary.json and the paper-style PNG plots; exit 0 if the run converged (1 mm / 0.1°), 1 if
not.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from fvs_rsi.analysis.ideal_loop import ServoRefused, run_ideal_loop
from fvs_rsi.analysis.plots import plot_run
from fvs_rsi.analysis.run_metrics import convergence_summary
from fvs_rsi.analysis.trajectory_io import write_trajectory_csv
from fvs_rsi.commands import CommandError
from fvs_rsi.config import load_settings
from fvs_rsi.control.features import desired_transform
from fvs_rsi.pose import pose_to_matrix
from sim.paper_scenario import PAPER_START_HOLE_IN_CAMERA

# Start poses of the hole in the camera frame (x y z m, a b c deg).
SCENARIOS = {"paper": PAPER_START_HOLE_IN_CAMERA}
MAX_DURATION_S = 3600.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="TOML config ([control], [target], ... apply)")
    parser.add_argument(
        "--scenario", choices=sorted(SCENARIOS), default="paper", help="start pose of the hole"
    )
    parser.add_argument("--duration", type=float, default=40.0, help="robot time to run, s")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots")


def run(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.duration) and 0.0 < args.duration <= MAX_DURATION_S):
        raise CommandError(f"--duration must be > 0 and <= {MAX_DURATION_S:g} s")
    settings = load_settings(args.config)
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CommandError(f"cannot create {args.out}: {exc.strerror}") from None
    start = SCENARIOS[args.scenario]
    try:
        trajectory = run_ideal_loop(settings, pose_to_matrix(*start), args.duration)
    except ServoRefused as exc:
        raise CommandError(str(exc)) from None
    summary = {
        "scenario": args.scenario,
        "duration_s": args.duration,
        "cycles": len(trajectory.t_s),
        "limiter": settings.control.limiter,
        "correction_frame": settings.rsi.correction_frame,
        "start_hole_in_camera": dict(
            zip(("x_m", "y_m", "z_m", "a_deg", "b_deg", "c_deg"), start, strict=True)
        ),
        "target": settings.target.model_dump(),
        **convergence_summary(
            trajectory.t_s,
            trajectory.position_error_mm,
            trajectory.axis_error_deg,
            trajectory.step_mm,
            trajectory.step_deg,
        ),
    }
    try:
        (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        write_trajectory_csv(args.out / "trajectory.csv", trajectory)
        if not args.no_plots:
            t_des = desired_transform(settings.target)
            plot_run(args.out, trajectory, t_des, f"simulate ({args.scenario})")
    except OSError as exc:
        raise CommandError(f"cannot write to {args.out}: {exc.strerror}") from None
    print(json.dumps(summary))
    return 0 if summary["converged"] else 1
