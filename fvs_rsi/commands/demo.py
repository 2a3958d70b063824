"""Run the paper's experiment end to end on this machine: emulator, service and synthetic camera.

The bundled KR 120 emulator runs in its own process and talks real RSI over UDP on loopback to
the service running here (uvloop), whose synthetic D435 worker renders each depth frame from the
RIst the robot reported, detects the hole and hands the pose back. The start is the paper's
(hole at 0.11, 0.005, 0.9 m, b = 8°, c = 27° in the camera frame), the goal [target].
"""

from __future__ import annotations

import argparse
import asyncio
import json
from collections.abc import Callable
from pathlib import Path

import uvloop
from rich.console import Console

from fvs_rsi.analysis.trajectory_io import write_trajectory_csv
from fvs_rsi.commands import CommandError
from fvs_rsi.commands.plot import plot_recording
from fvs_rsi.service.bundled import demo_settings, judge, run_demo
from fvs_rsi.service.bundled_insertion import (
    VisionOutage,
    emulator_args,
    insert_settings,
    judge_insertion,
    plot_insertion,
)
from fvs_rsi.service.runner import Service


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="TOML config ([control], [target], ... apply)")
    parser.add_argument("--out", type=Path, default=Path("demo-out"), help="output folder")
    parser.add_argument(
        "--duration", type=float, help="robot time to run, s (default 40, with --insert 120)"
    )
    parser.add_argument(
        "--insert",
        action="store_true",
        help="the insertion task: align, insert along the hole axis, retract ([insertion])",
    )
    parser.add_argument(
        "--vision-outage",
        type=float,
        metavar="S",
        help="with --insert: the camera loses the hole for S seconds while the tool moves in",
    )
    parser.add_argument(
        "--fusion", choices=("base", "camera"), help="override [vision] fusion for this run"
    )
    parser.add_argument("--fps", type=int, choices=(15, 30, 60, 90), help="camera frame rate")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    parser.add_argument(
        "--live", action="store_true", help="serve the Foxglove live view while it runs"
    )
    parser.add_argument(
        "--realtime-priority",
        type=int,
        default=10,
        metavar="N",
        help="SCHED_FIFO priority for the service (the emulator gets N+10) where permitted; "
        "0 = off (default 10)",
    )


def _progress(console: Console, duration_s: float) -> Callable[[Service, float], None]:
    def show(service: Service, elapsed_s: float) -> None:
        err = service.core.last_error_norm
        delay = service.core.session_counters.last_delay
        console.print(
            f"t = {elapsed_s:5.1f} / {duration_s:g} s   |e| = "
            f"{'   -   ' if err is None else f'{err * 1e3:7.2f}'} mm   robot late count = "
            f"{delay if delay is not None else '-'}   state = {service.core.state.value}",
            highlight=False,
        )

    return show


def run(args: argparse.Namespace) -> int:
    if args.duration is None:
        # The paper profile's whole task takes about 100 s (approach ~30 s, 2 x 32.5 s along the
        # axis at 20 mm/s); the run ends at Stop = 1 anyway.
        args.duration = 120.0 if args.insert else 40.0
    if not 0.0 < args.duration <= 3600.0:
        raise CommandError("--duration must be > 0 and <= 3600 s")
    if args.vision_outage is not None and not (args.insert and 0.0 < args.vision_outage <= 60.0):
        raise CommandError("--vision-outage needs --insert and must be > 0 and <= 60 s")
    if not 0 <= args.realtime_priority <= 89:
        raise CommandError("--realtime-priority must be 0..89")
    settings = demo_settings(args.config, args.fusion, args.fps, args.realtime_priority)
    if args.insert:
        settings = insert_settings(settings)
    if args.live:
        live = settings.telemetry.model_copy(update={"live": True})
        settings = settings.model_copy(update={"telemetry": live})
    record = args.out / "run.mcap"
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CommandError(f"cannot create {args.out}: {exc.strerror}") from None
    outage = VisionOutage(args.vision_outage) if args.vision_outage else None
    console = Console(stderr=True)
    console.print(f"fvs-rsi demo: the paper's experiment for {args.duration:g} s of robot time")
    with asyncio.Runner(loop_factory=uvloop.new_event_loop) as runner:
        demo = runner.run(
            run_demo(
                settings,
                args.duration,
                args.out,
                args.log_format,
                _progress(console, args.duration),
                record=record,
                emulator_args=emulator_args(settings) if args.insert else (),
                prepare=outage.install if outage else None,
            )
        )
    if demo.emulator_exit_code != 0 or not demo.emulator_summary:
        console.print(
            f"[red]the emulator ended with code {demo.emulator_exit_code}: see "
            f"{args.out / 'emulator.log'}[/red]"
        )
    summary, traj = judge(settings, demo)
    ok = summary["converged"]
    series = None
    if args.insert:
        summary["insertion"], series = judge_insertion(settings, demo)
        ok = summary["insertion"]["result"] == "inserted" and not summary["insertion"]["collided"]
        hook = demo.service.core.insertion
        end_s = demo.records[-1].t_s if demo.records else 0.0
        if hook is not None:  # the service's own view of the task, next to the truth
            summary["insertion_believed"] = hook.summary(end_s)
            if outage is not None:  # its start in seconds from the task's, as time_s counts
                task_start_s = min(hook.machine.entered_s.values(), default=end_s)
                summary["vision_outage"] = outage.summary(task_start_s)
    try:
        (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        write_trajectory_csv(args.out / "trajectory.csv", traj)
    except OSError as exc:
        raise CommandError(f"cannot write to {args.out}: {exc.strerror}") from None
    if not args.no_plots:  # drawn from the recording, as `fvs-rsi plot run.mcap` draws them
        title = "demo: KR 120 emulator + synthetic D435"
        plot_recording(record, args.out, args.config, title)
        if series is not None:
            plot_insertion(args.out, series, title)
    console.print_json(json.dumps(summary))
    return 0 if ok and demo.emulator_exit_code == 0 else 1
