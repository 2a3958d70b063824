"""Assembling the running service: the camera worker for ``[vision] source``, the Service, and
serving it in the background of an event loop. The CLI commands call these; so do tests and
benchmarks. The simulator (sim) is imported only when the synthetic camera is chosen.
"""

from __future__ import annotations

import asyncio
from pathlib import Path

from fvs_rsi.config import Settings
from fvs_rsi.errors import FvsRsiError
from fvs_rsi.logs import LogFormat
from fvs_rsi.service.events import RecordSink
from fvs_rsi.service.runner import Service
from fvs_rsi.service.status_file import StatusFile
from fvs_rsi.vision.worker import VisionWorker

__all__ = ["SetupError", "check_recording", "make_service", "make_vision", "serve_in_background"]


class SetupError(FvsRsiError):
    """The service cannot be assembled (a missing recording, a bad telemetry path): one line."""


def make_vision(settings: Settings, log_format: LogFormat = "json") -> VisionWorker:
    """The camera worker process for ``[vision] source`` (not started yet). The synthetic D435
    lives in sim (the world outside the service): it is handed in from there."""
    factory = None
    if settings.vision.source == "synthetic":
        from sim.synthetic_camera import SyntheticSourceFactory  # only the simulation needs sim

        factory = SyntheticSourceFactory(settings.vision, settings.camera.mount)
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
    records: RecordSink | None = None,
    status_path: Path | None = None,
) -> Service:
    """The Service with its camera worker (``with_vision``) and telemetry; SetupError (one
    line) when a file it needs cannot be used."""
    try:
        status = StatusFile(status_path) if status_path is not None else None
        vision = make_vision(settings, log_format) if with_vision else None
        return Service(settings, vision=vision, record_path=record, records=records, status=status)
    except (OSError, ValueError) as exc:
        raise SetupError(str(exc)) from None


async def serve_in_background(service: Service) -> asyncio.Task[int]:
    """``service.run()`` as a task, once it serves; if it ends before (the port is taken, ...),
    its error is raised here instead of leaving the caller waiting for a ready that never
    comes."""
    serve_task = asyncio.create_task(service.run())
    ready = asyncio.create_task(service.ready.wait())
    await asyncio.wait({serve_task, ready}, return_when=asyncio.FIRST_COMPLETED)
    if not ready.done():
        ready.cancel()
        await serve_task  # raises what ended it
        raise OSError("the service ended before it was ready")
    return serve_task
