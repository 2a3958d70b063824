"""Serve a robot controller over RSI: answer every <Rob> packet with the servo's correction."""

from __future__ import annotations

import argparse
import asyncio
import os
from pathlib import Path

import uvloop

from fvs_rsi.commands import CommandError
from fvs_rsi.config import load_settings
from fvs_rsi.service.app import make_service
from fvs_rsi.service.safety_checks import UnsafeStart, check_serve_start


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="TOML config file (default: $FVS_CONFIG)")
    parser.add_argument(
        "--record",
        type=Path,
        help="record the run: FILE.mcap (the Foxglove channels) or FILE.csv (one row a cycle)",
    )
    parser.add_argument(
        "--live", action="store_true", help="serve the Foxglove live view ([telemetry] live)"
    )
    parser.add_argument(
        "--status-file",
        type=Path,
        default=os.environ.get("FVS_STATUS_FILE") or None,
        help="rewrite this JSON file every second (a liveness signal; default: $FVS_STATUS_FILE)",
    )
    parser.add_argument(
        "--no-vision", action="store_true", help="run without a camera (answers zero corrections)"
    )
    parser.add_argument(
        "--timing-dump",
        type=Path,
        help="on exit write FILE.csv: each packet's receive/poll/core/send/done times and, for "
        "one taken late, what held it (gc, summary, flush, loop)",
    )


def run(args: argparse.Namespace) -> int:
    settings = load_settings(args.config)
    if args.live:
        live = settings.telemetry.model_copy(update={"live": True})
        settings = settings.model_copy(update={"telemetry": live})
    try:
        check_serve_start(settings, with_vision=not args.no_vision)
    except UnsafeStart as exc:
        raise CommandError(str(exc)) from None
    if args.timing_dump is not None and not args.timing_dump.parent.is_dir():
        raise CommandError(f"--timing-dump {args.timing_dump}: no such directory")
    service = make_service(
        settings,
        args.record,
        not args.no_vision,
        args.log_format,
        status_path=args.status_file,
        timing_dump=args.timing_dump,
    )
    try:
        with asyncio.Runner(loop_factory=uvloop.new_event_loop) as runner:
            return runner.run(service.run())
    except OSError as exc:  # e.g. the port is taken: one line from the service
        raise CommandError(str(exc)) from None
