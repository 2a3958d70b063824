"""Telemetry for the live view and the MCAP recording, off the 4 ms path.

On the packet path: the core appends its CycleRecord to ``records`` and the protocol's listener
appends (time, answer ns, robot missed) to ``answers`` — two stores into preallocated rings
(record_ring.py). Everything else happens in ``pump``, on the event loop between packets: once
per 1/pose_rate_hz the listener schedules it (``call_soon``) right after an answer went out, so
it runs in the ~3.5 ms before the next packet instead of at a moment that may delay one (a
fallback task pumps when no robot is talking). The pump takes what collected, keeps one cycle
per 1/pose_rate_hz (Decimator), builds the Foxglove messages and logs them into one Context,
from which the SDK writes the MCAP file and feeds the WebSocket view. The depth image comes
from the camera worker's DepthTap at image_rate_hz. The scene (wall, hole, frustum, goal) is
sent once a second.

A failed write (disk full) ends the recording with one warning; the service serves on.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import foxglove
import numpy as np
from foxglove.channels import (
    CameraCalibrationChannel,
    FrameTransformsChannel,
    ImageAnnotationsChannel,
    PoseInFrameChannel,
    RawImageChannel,
    SceneUpdateChannel,
)

from fvs_rsi.config import TelemetryConfig
from fvs_rsi.decimator import Decimator
from fvs_rsi.logs import get_logger
from fvs_rsi.pose import abc_to_matrix, invert, pose_to_matrix, rotation_angle_deg
from fvs_rsi.service import foxglove_messages as fm
from fvs_rsi.service.cycle_timing import CycleTiming
from fvs_rsi.service.events import CycleRecord, RecordSink, Reply
from fvs_rsi.service.live import start_live_view
from fvs_rsi.service.record_ring import RecordRing
from fvs_rsi.service.recording import open_mcap_recording
from fvs_rsi.vision.depth_tap import DepthTap
from fvs_rsi.vision.intrinsics import Intrinsics, nominal_d435
from fvs_rsi.vision.observation import HoleObservation

__all__ = ["SceneSpec", "TelemetryPublisher"]

log = get_logger("fvs_rsi.telemetry")

RING_SLOTS = 2048  # 8 s of cycles at 4 ms: the pump may stall this long before rows are lost
SCENE_PERIOD_S = 1.0


@dataclass(frozen=True)
class SceneSpec:
    """What the service knows of the cell besides the poses."""

    t_tcp_cam: np.ndarray  # 4x4, m: the camera mount
    t_des: np.ndarray  # 4x4, m: the desired T_cam_hole ([target])
    wall_size_m: tuple[float, float]
    hole_radius_m: float
    t_base_hole_true: np.ndarray | None = None  # simulation only: where the scene put the hole


class TelemetryPublisher:
    """Construct (opens the recording, starts the live view: OSError/ValueError, one line),
    hand ``records`` to the core and ``on_reply`` to the protocol, run ``pump``; ``close``."""

    def __init__(
        self,
        config: TelemetryConfig,
        spec: SceneSpec,
        record_path: Path | None = None,
        live: bool = False,
    ) -> None:
        self.config = config
        self.spec = spec
        self.records: RecordRing[CycleRecord] = RecordRing(RING_SLOTS)
        self.answers: RecordRing[tuple[float, int, bool]] = RecordRing(RING_SLOTS)
        self.forward: RecordSink | None = None  # where the records go on (the CSV, a judge)
        self.context = foxglove.Context()
        ctx = self.context
        self._tf = FrameTransformsChannel("/tf", context=ctx)
        self._hole = PoseInFrameChannel("/hole", context=ctx)
        self._depth = RawImageChannel("/depth", context=ctx)
        self._calibration = CameraCalibrationChannel("/depth/calibration", context=ctx)
        self._detection = ImageAnnotationsChannel("/detection", context=ctx)
        self._scene = SceneUpdateChannel("/scene", context=ctx)
        self._servo = foxglove.Channel(
            "/servo", schema=fm.JSON_SCHEMAS["/servo"], message_encoding="json", context=ctx
        )
        self._rsi = foxglove.Channel(
            "/rsi", schema=fm.JSON_SCHEMAS["/rsi"], message_encoding="json", context=ctx
        )
        self._poses = Decimator(config.pose_rate_hz)
        # Robot times are time.monotonic(); the files and the viewers want wall-clock time.
        self._wall_offset_s = time.time() - time.monotonic()
        self.record_path = record_path
        self._file = self._writer = None
        self._server: Any = None
        if record_path is not None:
            self._file, self._writer = open_mcap_recording(record_path, ctx)
        try:
            if live:
                self._server = start_live_view(config.live_host, config.live_port, ctx)
                url = f"ws://{config.live_host}:{self._server.port}"
                log.info("live view", url=url, subprotocol="foxglove.sdk.v1")
        except OSError:
            self._close_recording()
            raise
        self._core_delay: Callable[[], int | None] = lambda: None
        self._answer_ns: Callable[[], int] = lambda: 0
        self._tap: DepthTap | None = None
        self._peek: Callable[[], HoleObservation | None] = lambda: None
        self._last_tap_seq = 0
        self._intrinsics: Intrinsics = nominal_d435()
        self._last_scene_s = -math.inf
        self._window: list[tuple[float, int, bool]] = []
        self.messages = 0
        self.pump_ms: deque[float] = deque(maxlen=100_000)  # each pump's duration (~30 min)
        self.recording_failure: str | None = None
        self._alive = True
        self._period_s = 1.0 / config.pose_rate_hz
        self._next_pump_s = -math.inf
        self._last_pump_s = -math.inf
        self._loop: asyncio.AbstractEventLoop | None = None
        self.timing: CycleTiming | None = None  # the Service's, with serve --timing-dump

    @property
    def live_port(self) -> int | None:
        return self._server.port if self._server is not None else None

    # -- wiring (the Service calls these before serving) ------------------------------------
    def attach(
        self,
        robot_delay: Callable[[], int | None],
        last_answer_ns: Callable[[], int],
        vision: Any | None,
    ) -> None:
        self._core_delay = robot_delay
        self._answer_ns = last_answer_ns
        self._loop = asyncio.get_running_loop()
        if vision is not None:
            self._tap = getattr(vision, "depth_tap", None)
            self._peek = vision.peek

    def on_reply(self, now_s: float, reply: Reply) -> None:
        """The protocol's listener, on the packet path: one tuple into the ring and, once a
        pump period, the pump put on the loop to run right after this answer."""
        self.answers.append((now_s, self._answer_ns(), reply.event.robot_missed))
        if now_s >= self._next_pump_s and self._loop is not None:
            self._next_pump_s = now_s + self._period_s
            self._loop.call_soon(self._safe_pump)

    # -- the pump (event loop, between packets) ---------------------------------------------
    async def run(self) -> None:
        """The fallback: pump when no answer has scheduled it for two periods (no robot)."""
        while self._alive:
            await asyncio.sleep(self._period_s)
            if time.monotonic() - self._last_pump_s > 2.0 * self._period_s:
                self._safe_pump()

    def _safe_pump(self) -> None:
        if not self._alive:
            return
        try:
            if self.timing is None:
                self.pump(time.monotonic())
            else:  # serve --timing-dump: a packet it held up is blamed on it
                with self.timing.timed("pump"):
                    self.pump(time.monotonic())
        except Exception as exc:  # telemetry must never take the serving down with it
            error = f"{type(exc).__name__}: {exc}"
            log.error("telemetry stopped; serving goes on", error=error)
            self._alive = False
            self._close_recording()

    def pump(self, now_s: float) -> None:
        t0 = time.perf_counter()
        self._last_pump_s = now_s
        records = self.records.take()
        answers = self.answers.take()
        if self.forward is not None:
            for r in records:
                self.forward.append(r)
        k = 0
        for r in records:
            while k < len(answers) and answers[k][0] <= r.t_s:
                self._window.append(answers[k])
                k += 1
            if self._poses.due(r.t_s):
                self._cycle(r)
                self._window = []
        self._window.extend(answers[k:])
        self._images()
        if now_s - self._last_scene_s >= SCENE_PERIOD_S:
            self._last_scene_s = now_s
            s = self.spec
            self._scene.log(
                fm.scene(self._ns(now_s), s.wall_size_m, s.hole_radius_m, self._intrinsics),
                log_time=self._ns(now_s),
            )
        self._check_recording()
        self.pump_ms.append((time.perf_counter() - t0) * 1e3)

    def _ns(self, t_s: float) -> int:
        return round((t_s + self._wall_offset_s) * 1e9)

    def _cycle(self, r: CycleRecord) -> None:
        ns = self._ns(r.t_s)
        s = self.spec
        x, y, z, a, b, c = r.rist
        t_base_tcp = pose_to_matrix(x * 1e-3, y * 1e-3, z * 1e-3, a, b, c)
        t_base_cam = t_base_tcp @ s.t_tcp_cam
        tfs = [
            fm.transform(ns, "base", "tcp", t_base_tcp),
            fm.transform(ns, "tcp", "camera", s.t_tcp_cam),
        ]
        obs = self._peek()
        if obs is not None and obs.found and obs.t_cam_hole is not None:
            tfs.append(
                fm.transform(
                    self._ns(obs.capture_time_s), "camera", "hole_measured", obs.t_cam_hole
                )
            )
        if r.t_cam_hole is not None:
            t_base_hole = t_base_cam @ r.t_cam_hole
            tfs.append(fm.transform(ns, "base", "hole_fused", t_base_hole))
            # The goal: where the camera sees the hole at T_des, i.e. T_base_hole · T_des⁻¹.
            tfs.append(fm.transform(ns, "base", "camera_goal", t_base_hole @ invert(s.t_des)))
            self._hole.log(fm.hole_pose(ns, t_base_hole), log_time=ns)
        if s.t_base_hole_true is not None:
            tfs.append(fm.transform(ns, "base", "hole_true", s.t_base_hole_true))
        self._tf.log(fm.transforms(tfs), log_time=ns)
        korr = r.korr
        error = r.error if len(r.error) == 5 else (None,) * 5
        norm = math.sqrt(sum(e * e for e in r.error)) if len(r.error) == 5 else None
        self._servo.log(
            {
                **{f"e{i + 1}_mm": (None if e is None else e * 1e3) for i, e in enumerate(error)},
                "error_norm_mm": None if norm is None else norm * 1e3,
                "step_mm": math.hypot(korr[0], korr[1], korr[2]),
                "step_deg": rotation_angle_deg(abc_to_matrix(korr[3], korr[4], korr[5])),
                "state": r.state,
                "vision_age_s": r.vision_age_s,
            },
            log_time=ns,
        )
        window = self._window
        answer_us = [w[1] / 1e3 for w in window]
        self._rsi.log(
            {
                "ipoc": int(r.ipoc) if r.ipoc.isdigit() else 0,
                "packets": len(window),
                "late": sum(1 for w in window if w[2]),
                "delay": self._core_delay(),
                "answer_us_max": max(answer_us, default=0.0),
                "answer_us_last": answer_us[-1] if answer_us else 0.0,
            },
            log_time=ns,
        )
        self.messages += 4

    def _images(self) -> None:
        tap = self._tap.latest() if self._tap is not None else None
        if tap is None or tap.seq == self._last_tap_seq:
            return
        self._last_tap_seq = tap.seq
        self._intrinsics = tap.intrinsics
        ns = self._ns(tap.capture_time_s)
        self._depth.log(fm.depth_image(ns, tap.depth_mm), log_time=ns)
        self._calibration.log(fm.calibration(ns, tap.intrinsics), log_time=ns)
        self._detection.log(fm.detection(ns, tap.rim_px), log_time=ns)
        self.messages += 3

    def _check_recording(self) -> None:
        if self._file is None or self._file.failure is None:
            return
        self.recording_failure = self._file.failure
        log.warning(
            "recording stopped; serving goes on",
            path=str(self.record_path),
            error=self._file.failure,
        )
        self._close_recording()

    def _close_recording(self) -> None:
        writer, file = self._writer, self._file
        self._writer = self._file = None
        if writer is not None:
            with contextlib.suppress(RuntimeError):  # a failed file cannot be finished
                writer.close()
        if file is not None:
            file.close()

    def close(self) -> None:
        """The last rows, then the file's summary; stop the view."""
        self._safe_pump()
        self._close_recording()
        if self._server is not None:
            self._server.stop()
            self._server = None

    def totals(self) -> dict[str, Any]:
        return {
            "messages": self.messages,
            **{
                f"pump_ms_{name}": round(float(np.percentile(self.pump_ms, q)), 3)
                for name, q in (("p50", 50), ("p99", 99), ("max", 100))
                if self.pump_ms
            },
            "dropped": self.records.dropped,
            "recording_failure": self.recording_failure,
        }
