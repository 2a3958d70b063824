"""Assembling the running service: the camera worker for ``[vision] source``, the Service, and
serving it in the background of an event loop. The CLI commands call these; so do tests and
benchmarks. The simulator (sim) is imported only when the synthetic camera is chosen.
"""

from __future__ import annotations

import asyncio
from pathlib import Path

from fvs_rsi.config import Settings
from fvs_rsi.control.features import desired_transform
from fvs_rsi.errors import FvsRsiError
from fvs_rsi.logs import LogFormat
from fvs_rsi.service.events import RecordSink
from fvs_rsi.service.publisher import SceneSpec, TelemetryPublisher
from fvs_rsi.service.runner import Service
from fvs_rsi.service.status_file import StatusFile
from fvs_rsi.vision.worker import VisionWorker

__all__ = [
    "SetupError",
    "check_recording",
    "make_service",
    "make_vision",
    "scene_spec",
    "serve_in_background",
]


class SetupError(FvsRsiError):
    """The service cannot be assembled (a missing recording, a bad telemetry path): one line."""


def make_vision(
    settings: Settings, log_format: LogFormat = "json", image_rate_hz: float | None = None
) -> VisionWorker:
    """The camera worker process for ``[vision] source`` (not started yet). The synthetic D435
    lives in sim (the world outside the service): it is handed in from there. ``image_rate_hz``:
    it also hands out subsampled depth frames at this rate (for the telemetry)."""
    factory = None
    if settings.vision.source == "synthetic":
        from sim.synthetic_camera import SyntheticSourceFactory  # only the simulation needs sim

        factory = SyntheticSourceFactory(settings.vision, settings.camera.mount)
    elif settings.vision.source == "playback":
        check_recording(settings.vision.playback_file)
    return VisionWorker(
        settings.vision,
        settings.camera.mount,
        source_factory=factory,
        log_format=log_format,
        image_rate_hz=image_rate_hz,
        service_cpus=settings.rsi.cpu_affinity,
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
    timing_dump: Path | None = None,
) -> Service:
    """The Service with its camera worker (``with_vision``) and telemetry: ``record`` *.csv
    (per-cycle rows) or *.mcap (the Foxglove channels, publisher.py), and the live view if
    ``[telemetry] live``. SetupError (one line) when a file or port it needs cannot be used:
    all of it is checked here, before any robot is served."""
    suffix = record.suffix.lower() if record is not None else None
    if suffix not in (None, ".csv", ".mcap"):
        raise SetupError(f"{record}: name the recording *.mcap (Foxglove channels) or *.csv")
    mcap = record if suffix == ".mcap" else None
    publisher = None
    try:
        if mcap is not None or settings.telemetry.live:
            publisher = TelemetryPublisher(
                settings.telemetry, scene_spec(settings), mcap, settings.telemetry.live
            )
        rate = settings.telemetry.image_rate_hz if publisher is not None else None
        status = StatusFile(status_path) if status_path is not None else None
        vision = make_vision(settings, log_format, rate) if with_vision else None
        csv = record if suffix == ".csv" else None
        return Service(
            settings,
            vision=vision,
            record_path=csv,
            records=records,
            status=status,
            publisher=publisher,
            timing_dump=timing_dump,
        )
    except (OSError, ValueError) as exc:
        if publisher is not None:
            publisher.close()
        raise SetupError(str(exc)) from None


def scene_spec(settings: Settings) -> SceneSpec:
    """The cell as the telemetry draws it: mount, goal, the (synthetic scene's) wall and hole;
    where the hole truly is only when the scene is simulated."""
    m = settings.camera.mount
    syn = settings.vision.synthetic
    h = syn.hole
    true_hole = None
    if settings.vision.source == "synthetic":
        true_hole = h.matrix()
    return SceneSpec(
        t_tcp_cam=m.matrix(),
        t_des=desired_transform(settings.target),
        wall_size_m=(syn.wall_size_m[0], syn.wall_size_m[1]),
        hole_radius_m=syn.hole_radius,
        t_base_hole_true=true_hole,
    )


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
