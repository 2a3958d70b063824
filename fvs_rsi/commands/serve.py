"""Serve a robot controller over RSI: answer every <Rob> packet with the servo's correction."""

from __future__ import annotations

import argparse
import asyncio
import os
from pathlib import Path

import uvloop

from fvs_rsi.commands import CommandError
from fvs_rsi.config import Settings, load_settings
from fvs_rsi.logs import LogFormat
from fvs_rsi.service.runner import Service
from fvs_rsi.service.status_file import StatusFile
from fvs_rsi.vision.worker import VisionWorker
from sim.synthetic_camera import SyntheticSourceFactory


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="TOML config file (default: $FVS_CONFIG)")
    parser.add_argument("--record", type=Path, help="write per-cycle telemetry to this CSV file")
    parser.add_argument(
        "--status-file",
        type=Path,
        default=os.environ.get("FVS_STATUS_FILE") or None,
        help="rewrite this JSON file every second (a liveness signal; default: $FVS_STATUS_FILE)",
    )
    parser.add_argument(
        "--no-vision", action="store_true", help="run without a camera (answers zero corrections)"
    )


def make_vision(settings: Settings, log_format: LogFormat = "json") -> VisionWorker:
    """The camera worker process for ``[vision] source`` (not started yet). The synthetic D435
    lives in sim (the world outside the service): this composition root hands it in."""
    factory = None
    if settings.vision.source == "synthetic":
        factory = SyntheticSourceFactory(settings.vision)
    elif settings.vision.source == "playback":
        check_recording(settings.vision.playback_file)
    return VisionWorker(
        settings.vision, settings.camera.mount, source_factory=factory, log_format=log_format
    )


def check_recording(path: Path | None) -> None:
    """Read the first frame of the ``[vision] playback_file`` here: a recording that is missing
    or cannot be played would kill the camera worker at every restart while the service ran on
    blind. ValueError naming the file and the problem. (Reading a frame, not just opening the
    file: stopping a librealsense playback before its first frame arrived now and then crashes
    the process.)"""
    from fvs_rsi.vision.playback import read_recorded_frame  # librealsense: only when needed

    if path is None:
        raise ValueError("[vision] source = 'playback' needs playback_file")
    read_recorded_frame(path, 0)


def make_service(
    settings: Settings,
    record: Path | None,
    with_vision: bool = True,
    log_format: LogFormat = "json",
    status_path: Path | None = None,
) -> Service:
    try:
        status = StatusFile(status_path) if status_path is not None else None
        vision = make_vision(settings, log_format) if with_vision else None
        return Service(settings, vision=vision, record_path=record, status=status)
    except (OSError, ValueError) as exc:
        raise CommandError(str(exc)) from None


def run(args: argparse.Namespace) -> int:
    settings = load_settings(args.config)
    service = make_service(
        settings, args.record, not args.no_vision, args.log_format, args.status_file
    )
    try:
        with asyncio.Runner(loop_factory=uvloop.new_event_loop) as runner:
            return runner.run(service.run())
    except OSError as exc:  # e.g. the port is taken
        raise CommandError(
            f"cannot serve on {settings.rsi.host}:{settings.rsi.port}: {exc}"
        ) from None
