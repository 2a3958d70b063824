"""The scan through RSI: the robot moves the camera from viewpoint to viewpoint with the servo
(the same v_max / w_max-limited, supervised corrections as ``fvs-rsi serve``), and the camera's
detections are counted at each. This is the mode a user runs on the real cell.

It runs in the service's event loop, next to ``Service.run()``, and drives the service through
two ServiceCore hooks: ``hold_hole`` (servo on a fixed hole pose in BASE) and ``set_target``.
It learns what the robot does from the core's cycle events (``RobotWatch``, subscribed to the
Service) and the camera's observations (``ObservationTap``), and waits on those, not on a timer.

1. Wait for the robot's packets. Meanwhile the service answers zero corrections: the camera's
   observations reach the scan, not the servo (``ObservationTap``), so it has no hole pose.
2. Localise the hole: the first ``LOCALISE_FRAMES`` good detections, each moved into BASE with
   the RIst at its capture time, combined (component-wise medians of centre and axis).
3. Check the workspace from there: every viewpoint's TCP pose inside the POSCORR envelope
   around the start, and whatever else the caller checks (the arm's reach). A refusal
   (GridError) ends the scan here, before anything has moved.
4. Hold that hole pose in the core; then for each viewpoint, in a serpentine order that keeps
   the moves short: set it as the target, wait until the servo's |e| stays below ``settle_m``
   for ``SETTLE_HOLD_S``, and take the next ``frames`` observations captured after that as the
   attempts. The hole is held, not re-measured: the camera goes to viewpoints from which it may
   well not see it.

Robot-side trouble (the packets stop, a new RSI session, the supervisor stopping, e.g. at the
POSCORR envelope, a viewpoint not reached within ``settle_timeout_s``) ends the scan with the
results so far and the reason; the caller then stops the service (Stop = 1).
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from fvs_rsi.config import ScanConfig
from fvs_rsi.errors import FvsRsiError
from fvs_rsi.pose import angle_between_deg, invert
from fvs_rsi.scan.attempts import Attempt, ViewpointResult, judge_attempt, summarise
from fvs_rsi.scan.grid import Viewpoint
from fvs_rsi.scan.robot_watch import RobotWatch
from fvs_rsi.scan.workspace import TcpCheck, check_workspace, envelope_check
from fvs_rsi.service.runner import Service
from fvs_rsi.vision.hole_frame import hole_frame
from fvs_rsi.vision.observation import HoleObservation

LOCALISE_FRAMES = 10
SETTLE_HOLD_S = 0.1  # |e| below settle_m this long: the camera has arrived
ROBOT_SILENT_S = 1.0  # no packet for this long: the robot has left RSI
# The longest the scan sleeps without news (an observation, an arrival, a problem): it then
# checks the deadlines and whether the robot has gone silent.
_WAKE_AT_LEAST_S = 0.25
_HISTORY_TOLERANCE_S = 0.012  # a capture time this far outside the RIst history is not used
_BASE_DOWN = np.array([0.0, 0.0, -1.0])  # the hole frame's x reference (paper-notes.md)

ProgressCallback = Callable[[int, int, str], None]  # done, total, status text
# Each attempt's observation, with the watch that holds the RIst history (for a caller that
# wants more than the success counts: the calibration records the views). It returns whether
# the frame counts as one of the viewpoint's attempts: False (the robot was still creeping when
# it was captured) makes the scan wait for another frame, up to the viewpoint's deadline.
AttemptCallback = Callable[[HoleObservation, RobotWatch], bool]


class Route(Protocol):
    """What the scan visits: a Grid, or any list of viewpoints in the order to visit them."""

    @property
    def shape(self) -> tuple[int, ...]: ...

    def viewpoints(self) -> list[Viewpoint]: ...

    def visiting_order(self) -> list[int]: ...


class ScanAborted(FvsRsiError):
    """The scan cannot go on; the message says why, in one line."""


class ObservationTap:
    """Stands between the Service and the vision worker: the worker's observations go to the
    scan, not to the servo (which drives on the held hole); TCP poses go to the worker as
    usual. The lifecycle calls the Service makes are passed on."""

    def __init__(self, worker: Any) -> None:
        self._worker = worker
        self._pending: deque[HoleObservation] = deque()
        self.wake: asyncio.Event | None = None  # set on each new observation (the scan's)

    def start(self) -> None:
        self._worker.start()

    def stop(self) -> None:
        self._worker.stop()

    def restart(self) -> None:
        self._worker.restart()

    @property
    def alive(self) -> bool:
        return self._worker.alive

    def poll(self) -> None:
        """The Service's per-packet poll: keeps the observation for the scan, gives nothing."""
        obs = self._worker.poll()
        if obs is not None:
            self._pending.append(obs)
            if self.wake is not None:
                self.wake.set()

    def publish_tcp_pose(self, time_s: float, t_base_tcp: np.ndarray) -> None:
        self._worker.publish_tcp_pose(time_s, t_base_tcp)

    def take(self) -> list[HoleObservation]:
        """The observations that came since the last call, oldest first."""
        out = list(self._pending)
        self._pending.clear()
        return out


@dataclass
class RsiScanResult:
    results: dict[int, ViewpointResult]  # by index into grid.viewpoints()
    t_base_hole: np.ndarray | None  # the localised hole
    problem: str | None  # why the scan ended early (None: every viewpoint measured)
    settle_s: list[float]  # time from a viewpoint's target to its arrival
    # With the truth known: how far the camera was from each viewpoint when it measured there
    # (its position, mm, and its optical axis, deg; the roll about the axis is not controlled).
    arrival_errors: list[tuple[float, float]]


class RsiScanner:
    def __init__(
        self,
        service: Service,
        tap: ObservationTap,
        grid: Route,
        scan: ScanConfig,
        extra_checks: Sequence[TcpCheck] = (),
        true_t_base_hole: np.ndarray | None = None,
        connect_timeout_s: float = 60.0,
        on_progress: ProgressCallback | None = None,
        on_attempt: AttemptCallback | None = None,
    ) -> None:
        self.service = service
        self.core = service.core
        self.tap = tap
        self.watch = RobotWatch(SETTLE_HOLD_S)
        tap.wake = self.watch.wake
        service.subscribe(self.watch.on_reply)
        self.grid = grid
        self.scan = scan
        self.extra_checks = tuple(extra_checks)
        self.truth = true_t_base_hole
        self.connect_timeout_s = connect_timeout_s
        self.on_progress = on_progress
        self.on_attempt = on_attempt
        s = service.settings
        self.t_tcp_cam = s.camera.mount.matrix()
        self.min_quality = s.vision.min_quality
        self.fps = s.vision.fps
        self._result = RsiScanResult({}, None, None, [], [])

    async def run(self) -> RsiScanResult:
        """Every viewpoint measured, or the results so far and why it stopped. GridError when
        the workspace check refuses the grid (nothing has moved then)."""
        out = self._result = RsiScanResult({}, None, None, [], [])
        try:
            await self._wait_for_robot()
            out.t_base_hole, t_base_tcp_start = await self._localise()
            self._check_workspace(out.t_base_hole, t_base_tcp_start)
            self.core.hold_hole(out.t_base_hole)
            viewpoints = self.grid.viewpoints()
            order = self.grid.visiting_order()
            for done, index in enumerate(order):
                vp = viewpoints[index]
                where = f"d {vp.d_m:g} l {vp.l_m:g} θ {vp.theta_deg:g} φ {vp.phi_deg:g}"
                self._progress(done, f"moving to {where}")
                out.settle_s.append(await self._go_to(vp))
                out.results[index] = await self._measure(vp)
                self._progress(done + 1, "measured")
        except ScanAborted as exc:
            out.problem = str(exc)
        finally:
            self.core.hold_hole(None)
        return out

    # -- steps ----------------------------------------------------------------------------------
    async def _wait_for_robot(self) -> None:
        deadline = time.monotonic() + self.connect_timeout_s
        self._progress(0, "waiting for the robot's RSI packets")
        while self.watch.cycles == 0:
            if time.monotonic() > deadline:
                raise ScanAborted(
                    f"no RSI packets from the robot within {self.connect_timeout_s:g} s"
                )
            await self._news(deadline)

    async def _localise(self) -> tuple[np.ndarray, np.ndarray]:
        """T_base_hole from the first good detections, and the TCP pose at the start."""
        self._progress(0, "localising the hole")
        # Until the camera's first frame the worker may still be starting (a process spawn,
        # seconds on a loaded machine): that wait counts against the connect timeout.
        deadline = time.monotonic() + self.connect_timeout_s
        centres: list[np.ndarray] = []
        axes: list[np.ndarray] = []
        seen = 0
        while len(centres) < LOCALISE_FRAMES:
            self._robot_problem()
            if time.monotonic() > deadline:
                raise ScanAborted(
                    f"the camera does not see the hole from the start pose ({seen} frames, "
                    f"{len(centres)} good detections; need {LOCALISE_FRAMES})"
                )
            for obs in self.tap.take():
                if seen == 0:
                    deadline = time.monotonic() + 5.0 + 3.0 * LOCALISE_FRAMES / self.fps
                seen += 1
                t_base_tcp = self._tcp_at(obs.capture_time_s)
                if not (obs.found and obs.quality >= self.min_quality) or t_base_tcp is None:
                    continue
                t_base_hole = t_base_tcp @ self.t_tcp_cam @ obs.t_cam_hole
                centres.append(t_base_hole[:3, 3])
                axes.append(t_base_hole[:3, 2])
            if len(centres) < LOCALISE_FRAMES:
                await self._news(deadline)
        start = self._tcp_at(time.monotonic(), tolerance_s=0.1)
        if start is None:
            raise ScanAborted("no current TCP pose from the robot")
        # Component-wise medians: one wild detection among the ten does not move the result.
        axis = np.median(axes, axis=0)
        centre = np.median(centres, axis=0)
        return hole_frame(centre, axis / np.linalg.norm(axis), _BASE_DOWN), start

    def _check_workspace(self, t_base_hole: np.ndarray, t_base_tcp_start: np.ndarray) -> None:
        rsi = self.service.settings.rsi
        checks = (envelope_check(t_base_tcp_start, rsi.poscorr, rsi.correction_frame),)
        check_workspace(
            self.grid.viewpoints(),
            t_base_hole,
            self.t_tcp_cam,
            checks + self.extra_checks,
            (t_base_tcp_start @ self.t_tcp_cam)[:3, :3],
        )

    async def _go_to(self, vp: Viewpoint) -> float:
        """Servo to the viewpoint; the seconds it took to arrive."""
        watch = self.watch
        self.core.set_target(vp.target())
        watch.expect_arrival(self.scan.settle_m)
        t0 = time.monotonic()
        deadline = t0 + self.scan.settle_timeout_s
        while watch.arrived_s is None:
            self._robot_problem()
            if time.monotonic() > deadline:
                err = watch.error_norm
                shown = "-" if err is None else f"{err * 1e3:.1f} mm"
                state = "-" if watch.state is None else watch.state.value
                raise ScanAborted(
                    f"viewpoint d = {vp.d_m:g} m, l = {vp.l_m:g} m, theta = {vp.theta_deg:g}, "
                    f"phi = {vp.phi_deg:g} deg not reached within {self.scan.settle_timeout_s:g} "
                    f"s (|e| = {shown}, state {state})"
                )
            await self._news(deadline)
        return watch.arrived_s - t0

    async def _measure(self, vp: Viewpoint) -> ViewpointResult:
        """The next ``frames`` observations captured from the viewpoint, judged."""
        since = time.monotonic()
        self.tap.take()  # frames captured on the way here do not count
        if self.truth is not None:
            self._arrival_error(vp, since)
        frames = self.scan.frames
        deadline = since + 5.0 + 3.0 * frames / self.fps
        attempts: list[Attempt] = []
        while len(attempts) < frames and time.monotonic() < deadline:
            await self._news(deadline)
            self._robot_problem()
            for obs in self.tap.take():
                if obs.capture_time_s < since or len(attempts) >= frames:
                    continue
                if self.on_attempt is not None and not self.on_attempt(obs, self.watch):
                    continue
                truth = None
                if self.truth is not None:
                    t_base_tcp = self._tcp_at(obs.capture_time_s)
                    if t_base_tcp is not None:
                        truth = invert(t_base_tcp @ self.t_tcp_cam) @ self.truth
                attempts.append(
                    judge_attempt(obs.found, obs.quality, obs.t_cam_hole, self.min_quality, truth)
                )
        return summarise(vp, attempts)

    # -- helpers --------------------------------------------------------------------------------
    def _arrival_error(self, vp: Viewpoint, time_s: float) -> None:
        t_base_tcp = self._tcp_at(time_s, tolerance_s=0.1)
        if t_base_tcp is None or self.truth is None:
            return
        actual = invert(self.truth) @ t_base_tcp @ self.t_tcp_cam  # T_hole_cam, true
        nominal = vp.t_hole_cam()
        error_mm = float(np.linalg.norm(actual[:3, 3] - nominal[:3, 3])) * 1e3
        self._result.arrival_errors.append(
            (error_mm, angle_between_deg(actual[:3, 2], nominal[:3, 2]))
        )

    def _tcp_at(
        self, time_s: float, tolerance_s: float = _HISTORY_TOLERANCE_S
    ) -> np.ndarray | None:
        return self.watch.tcp_at(time_s, tolerance_s)

    async def _news(self, deadline_s: float) -> None:
        """Until an observation, an arrival or a problem comes in, the deadline (time.monotonic)
        passes or _WAKE_AT_LEAST_S goes by, whichever is first."""
        wake = self.watch.wake
        wait_s = min(_WAKE_AT_LEAST_S, deadline_s - time.monotonic())
        if wait_s > 0.0 and not wake.is_set():
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(wake.wait(), wait_s)
        wake.clear()

    def _robot_problem(self) -> None:
        """ScanAborted if the robot has gone or the service has stopped it."""
        last = self.watch.last_packet_s
        if last is None or time.monotonic() - last > ROBOT_SILENT_S:
            raise ScanAborted(
                f"the robot stopped sending RSI packets (none for {ROBOT_SILENT_S:g} s)"
            )
        if self.watch.problem is not None:
            raise ScanAborted(self.watch.problem)

    def _progress(self, done: int, text: str) -> None:
        if self.on_progress is not None:
            self.on_progress(done, int(np.prod(self.grid.shape)), text)
