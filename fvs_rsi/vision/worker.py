"""The vision worker: camera -> detector -> latest-value handoff, in a process of its own.

Why a process: detection is CPU-bound numpy/SciPy work of several milliseconds a frame; in a
thread of the service it would hold the GIL and stall the 4 ms RSI loop (design.md: a CPU thread
pushes a 4 ms echo to ~10 ms). The worker is started with the *spawn* method (a fresh
interpreter: forking a process that runs uvloop and threads is unsafe).

The service side (this class, in the service process) never blocks: ``poll`` and
``publish_tcp_pose`` are a few microseconds of shared-memory access (handoff.py).

In the worker, for each frame:
- the camera pose: synthetic frames are rendered from the newest TCP pose the service
  published (T_base_cam = T_base_tcp·T_tcp_cam, the mount), and that pose's time is the capture
  time; for a real camera or a recording the pose at the capture time is interpolated from the
  ring of recent TCP poses;
- the reference direction (the hole frame's x axis): base −Z seen from the camera at capture
  time; before any TCP pose has come, camera +y (the image's down) stands in;
- the detector, told the previous estimate (if under 1 s old): it searches the region around
  that hole's image first (a tracked frame costs a few ms; the full frame when that fails) and
  keeps to the same hole. A frame that does not fit its intrinsics is an observation with
  reason "bad_frame", never a pose.

A crash (an exception in the camera or the detector, or the process killed) ends the process:
``alive`` turns False and ``error`` tells why; the service decides what to do (``restart``).
The other way round, a service process that dies without stopping the worker (SIGKILL, a
crash, the OOM killer) takes the worker with it: on Linux the kernel kills the worker at once,
even one blocked inside its camera (child_lifetime.die_with_parent); elsewhere the worker sees it
within a frame (``parent.is_alive()``). So it never outlives the service, keeps rendering for no
one or holds the camera a restarted service needs. The worker is spawned from the thread that
calls ``start`` (the kernel's "parent"): the service's loop thread, or for a restart the
loop's default executor's thread, which lives until the loop is closed, after the service has
stopped the worker.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import time
import traceback
from collections.abc import Callable
from typing import Any

import numpy as np

from fvs_rsi.child_lifetime import die_with_parent
from fvs_rsi.config import PoseConfig, VisionConfig
from fvs_rsi.logs import LogFormat, configure_logging, get_logger
from fvs_rsi.pose import interpolate
from fvs_rsi.realtime import background_cpus, background_priority, own_session
from fvs_rsi.vision.depth_tap import DepthTap
from fvs_rsi.vision.detector import BAD_FRAME, DetectorParams, detect_hole
from fvs_rsi.vision.frames import CameraPose, FrameSource
from fvs_rsi.vision.handoff import Handoff
from fvs_rsi.vision.observation import HoleObservation

SourceFactory = Callable[[], FrameSource]

_BASE_DOWN = np.array([0.0, 0.0, -1.0])
_CAMERA_DOWN = np.array([0.0, 1.0, 0.0])
_PREVIOUS_MAX_AGE_S = 1.0
_POSE_MAX_GAP_S = 0.1  # a TCP pose further than this from the capture time is not used
_SUMMARY_PERIOD_S = 5.0


class RealSenseFactory:
    """The live camera per ``[vision]`` (picklable: built again in the worker)."""

    def __init__(self, vision: VisionConfig) -> None:
        self.width, self.height, self.fps = vision.width, vision.height, vision.fps
        self.filters = tuple(vision.filters)
        self.serial = vision.serial

    def __call__(self) -> FrameSource:
        from fvs_rsi.vision.realsense import RealSenseSource

        return RealSenseSource(self.width, self.height, self.fps, self.filters, self.serial)


class PlaybackFactory:
    """A recording per ``[vision] playback_file`` (at its recorded pace, or as fast as read)."""

    def __init__(self, vision: VisionConfig) -> None:
        self.path = vision.playback_file
        self.real_time = vision.playback_real_time

    def __call__(self) -> FrameSource:
        from fvs_rsi.vision.playback import PlaybackSource

        assert self.path is not None  # [vision] requires playback_file for this source
        return PlaybackSource(self.path, real_time=self.real_time)


class VisionWorker:
    def __init__(
        self,
        vision: VisionConfig,
        mount: PoseConfig,
        source_factory: SourceFactory | None = None,
        log_format: LogFormat = "json",
        log_level: str = "info",
        image_rate_hz: float | None = None,
        service_cpus: list[int] | None = None,
    ) -> None:
        """``source_factory`` builds the frame source inside the worker (it must pickle). For
        "realsense" and "playback" it defaults to the camera or the file of ``vision``; the
        synthetic camera lives in ``sim`` and is passed in by the composition root:
        ``sim.synthetic_camera.SyntheticSourceFactory(vision)``. ``image_rate_hz``: also hand
        a subsampled copy of the depth frames out at this rate (``depth_tap``; telemetry).
        The worker runs below the service (``[vision] worker_policy`` / ``worker_nice``:
        realtime.background_priority), in a session of its own (``worker_session``) and, where
        there are 2 or more cores, off the service's ``service_cpus`` ([rsi] cpu_affinity)."""
        if source_factory is None:
            if vision.source == "realsense":
                source_factory = RealSenseFactory(vision)
            elif vision.source == "playback":
                source_factory = PlaybackFactory(vision)
            else:
                raise ValueError(
                    "[vision] source = 'synthetic' needs the synthetic camera from sim: pass "
                    "source_factory=sim.synthetic_camera.SyntheticSourceFactory(vision)"
                )
        self.vision = vision
        self.t_tcp_cam = mount.matrix()
        self._factory = source_factory
        self._log = (log_format, log_level)
        self._placement = (
            background_cpus(service_cpus or []),
            vision.worker_policy,
            vision.worker_nice,
            vision.worker_session == "own",
        )
        self._ctx = mp.get_context("spawn")
        self._handoff = Handoff(self._ctx.RawArray("B", Handoff.size()))
        self._stop_event = self._ctx.Event()
        self.depth_tap = DepthTap(image_rate_hz) if image_rate_hz else None
        self._proc: Any = None
        self._last_version = 0
        self._last_seq = 0

    # -- lifecycle ---------------------------------------------------------------------------------
    def start(self) -> None:
        if self._proc is not None and self._proc.is_alive():
            return
        self._stop_event.clear()
        self._proc = self._ctx.Process(
            target=_worker_main,
            args=(
                self._handoff,
                self._stop_event,
                self._factory,
                self.t_tcp_cam,
                self.vision.min_quality,
                detector_params(self.vision),
                self._log,
                self.depth_tap,
                self._placement,
            ),
            name="fvs-vision",
            daemon=True,
        )
        self._proc.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        proc = self._proc
        if proc is None:
            return
        self._stop_event.set()
        proc.join(timeout_s)
        if proc.is_alive():
            proc.terminate()
            proc.join(1.0)
        if proc.is_alive():
            proc.kill()
            proc.join(1.0)
        self._proc = None

    def restart(self) -> None:
        self.stop()
        self.start()

    @property
    def alive(self) -> bool:
        return self._proc is not None and self._proc.is_alive()

    @property
    def pid(self) -> int | None:
        return self._proc.pid if self._proc is not None else None

    @property
    def error(self) -> str | None:
        """Why the worker died (its last exception), if it did."""
        text = self._handoff.status()[2]
        return text or None

    # -- the service's side of the handoff (non-blocking, microseconds) ---------------------------
    def poll(self) -> HoleObservation | None:
        """The newest observation not returned yet, or None."""
        version = self._handoff.observation_version()
        if version == self._last_version:
            return None
        obs = self._handoff.latest_observation()
        if obs is None:  # a write in progress: next time
            return None
        self._last_version = version
        if obs.seq <= self._last_seq:
            return None
        self._last_seq = obs.seq
        return obs

    def publish_tcp_pose(self, time_s: float, t_base_tcp: np.ndarray) -> None:
        self._handoff.publish_tcp_pose(time_s, t_base_tcp)

    def peek(self) -> HoleObservation | None:
        """The newest observation, whether or not ``poll`` returned it (for telemetry)."""
        return self._handoff.latest_observation()


def detector_params(vision: VisionConfig) -> DetectorParams:
    """The detector's settings from ``[vision]``."""
    return DetectorParams(
        expected_radius_m=vision.expected_radius_m, radius_tolerance=vision.radius_tolerance
    )


def pose_at(samples: list[tuple[float, np.ndarray]], time_s: float) -> np.ndarray | None:
    """T_base_tcp at ``time_s`` from time-sorted samples: interpolated between the two around it,
    else the nearest one if within _POSE_MAX_GAP_S, else None."""
    if not samples:
        return None
    times = np.array([s[0] for s in samples])
    k = int(np.searchsorted(times, time_s))
    if 0 < k < len(samples):
        (t0, p0), (t1, p1) = samples[k - 1], samples[k]
        return interpolate(p0, p1, (time_s - t0) / (t1 - t0)) if t1 > t0 else p1
    t_near, p_near = samples[0] if k == 0 else samples[-1]
    return p_near if abs(t_near - time_s) <= _POSE_MAX_GAP_S else None


def _worker_main(
    handoff: Handoff,
    stop_event: Any,
    factory: SourceFactory,
    t_tcp_cam: np.ndarray,
    min_quality: float,
    params: DetectorParams,
    log: tuple[LogFormat, str],
    tap: DepthTap | None = None,
    placement: tuple[list[int], str, int, bool] = ([], "idle", 19, False),
) -> None:
    die_with_parent()  # before the camera is opened: a worker blocked in it still ends
    configure_logging(*log)
    logger = get_logger("fvs_rsi.vision.worker")
    _step_aside(*placement, logger)
    try:
        _run(handoff, stop_event, factory, t_tcp_cam, min_quality, params, logger, tap)
    except Exception as exc:  # whatever it was: report it, then die
        text = f"{type(exc).__name__}: {exc}"
        handoff.beat(time.monotonic(), text)
        logger.error("vision worker failed", error=text, traceback=traceback.format_exc())
        raise SystemExit(1) from None


def _step_aside(cpus: list[int], policy: str, nice: int, session: bool, logger: Any) -> None:
    """A program of its own to the scheduler, below the service, on other cores: a packet that
    arrives while a frame is detected is answered at once (the service runs on a core the
    worker does not use, or preempts it), and a host load on the other cores still leaves the
    worker its share of them (realtime.own_session). Where that is not permitted (a container's
    seccomp profile) the worker runs on as it was, said in one line. ``session``: start a
    session of its own ([vision] worker_session = "own")."""
    problems = [own_session() if session else None, background_priority(policy, nice)]
    if cpus:
        with contextlib.suppress(OSError, ValueError):
            os.sched_setaffinity(0, cpus)
        if sorted(os.sched_getaffinity(0)) != sorted(cpus):
            problems.append(f"CPU affinity {cpus} not set")
    said = "; ".join(p for p in problems if p)
    if said:
        logger.warning("vision worker not moved out of the service's way", problems=said)
    else:
        logger.info(
            "vision worker below the service",
            policy=policy,
            nice=os.getpriority(os.PRIO_PROCESS, 0),
            own_session=session,
            cpus=cpus or None,
        )


def _run(
    handoff: Handoff,
    stop_event: Any,
    factory: SourceFactory,
    t_tcp_cam: np.ndarray,
    min_quality: float,
    params: DetectorParams,
    logger: Any,
    tap: DepthTap | None = None,
) -> None:
    source = factory()
    source.start()
    logger.info("vision worker started", source=type(source).__name__)
    seq = handoff.last_observation_seq()  # continue the count across restarts
    previous: tuple[float, np.ndarray] | None = None
    frames = found = 0
    detect_s: list[float] = []
    last_summary = time.monotonic()
    ended = False
    parent = mp.parent_process()  # the service; None only outside a worker process
    try:
        while not stop_event.is_set():
            if parent is not None and not parent.is_alive():
                logger.warning("the service process is gone; vision worker ends")
                break
            handoff.beat(time.monotonic())

            def camera_pose() -> CameraPose | None:
                tcp = handoff.latest_tcp_pose()
                return CameraPose(tcp[0], tcp[1] @ t_tcp_cam) if tcp is not None else None

            frame = source.next_frame(camera_pose)
            if frame is None:
                if source.finished and not ended:
                    ended = True
                    logger.info("recording ended; no more observations")
                if source.finished:
                    stop_event.wait(0.05)
                continue
            t_base_tcp = pose_at(handoff.tcp_poses(), frame.capture_time_s)
            if t_base_tcp is not None:
                ref = (t_base_tcp @ t_tcp_cam)[:3, :3].T @ _BASE_DOWN
            else:
                ref = _CAMERA_DOWN
            prior = None
            if previous is not None and frame.capture_time_s - previous[0] < _PREVIOUS_MAX_AGE_S:
                prior = previous[1]
            t0 = time.perf_counter()
            try:
                det = detect_hole(
                    frame.depth, frame.intrinsics, ref, depth_units_m=frame.depth_units_m,
                    previous=prior, params=params,
                )  # fmt: skip
            except ValueError as exc:
                # A frame that does not fit its own description (e.g. a recording whose
                # resolution changed mid-stream): no pose from it, and the worker goes on.
                logger.warning("unusable depth frame", error=str(exc))
                det = BAD_FRAME
            detect_s.append(time.perf_counter() - t0)
            if tap is not None:
                tap.offer(frame, det.t_cam_hole if det.found else None, det.radius_m)
            seq += 1
            handoff.publish_observation(
                HoleObservation(
                    seq=seq,
                    capture_time_s=frame.capture_time_s,
                    found=det.found,
                    reason=det.reason,
                    t_cam_hole=det.t_cam_hole,
                    radius_m=det.radius_m,
                    quality=det.score,
                )
            )
            frames += 1
            if det.found and det.t_cam_hole is not None and det.score >= min_quality:
                found += 1
                previous = (frame.capture_time_s, det.t_cam_hole)
            now = time.monotonic()
            if now - last_summary >= _SUMMARY_PERIOD_S:
                logger.info(
                    "vision",
                    frames=frames,
                    found=found,
                    detect_ms_median=round(float(np.median(detect_s)) * 1e3, 2),
                    detect_ms_max=round(max(detect_s) * 1e3, 2),
                )
                frames = found = 0
                detect_s.clear()
                last_summary = now
    finally:
        source.stop()
        logger.info("vision worker stopped")
