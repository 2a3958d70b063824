"""The closed loop without sockets or clock: deterministic, and fast enough for many scenarios.

ServiceCore answers the emulator's own robot (sim.rsi_robot.RsiRobot on sim.robot_model, the
pure state machine the emulator process runs, configured from the very command line
``fvs-rsi demo`` gives it: KR 120 kinematics, POSCORR, servo lag), cycle by cycle on robot time
k·τ. Between them the emulator's seeded fault plan (sim.faults) loses packets and answers
(drop_packets, drop_answers, the outage window) or duplicates packets; reordering needs the
emulator's socket edge and runs over UDP. The camera is a stream of observations: every 1/fps s
a frame is captured from the robot's actual pose (RIst) at that moment, the hole is seen as it
truly is from there plus detector-like noise, and the observation reaches the service
``latency_s`` later, as the vision worker's would. Vision faults act on that stream.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fvs_rsi.config import Settings
from fvs_rsi.pose import invert, make_transform, rotvec_to_matrix
from fvs_rsi.service.bundled import emulator_command
from fvs_rsi.service.core import ServiceCore
from sim import paper_scenario
from sim.emulator_cli import build_parser, config_from_args
from sim.faults import FaultConfig, FaultPlan
from sim.robot_model import RobotModel
from sim.rsi_robot import RsiRobot

NO_FAULTS = FaultConfig()


@dataclass(frozen=True)
class VisionFaults:
    """Times in s of robot time; each window is [start, end)."""

    blackout: tuple[float, float] | None = None  # no frame is captured
    low_quality: tuple[float, float] | None = None  # frames score 0.3 (below min_quality)
    low_quality_every: int = 1  # ... every n-th frame of the window (1: all of them)
    outliers_at: tuple[float, ...] = ()  # the first frame at or after each time is displaced
    outlier_burst: int = 1  # ... and so are the frames after it, this many in all
    outlier_offset_m: tuple[float, float, float] = (0.05, 0.0, 0.0)  # in the camera frame


@dataclass(frozen=True)
class Camera:
    fps: float = 30.0
    latency_s: float = 0.03  # capture -> observation in the service (detection takes ~10-30 ms)
    noise_m: float = 0.0005  # per axis, camera frame: about the detector's at 0.6-0.9 m
    noise_deg: float = 0.05
    seed: int = 0
    faults: VisionFaults = field(default_factory=VisionFaults)


@dataclass
class PureRun:
    core: ServiceCore
    robot: RsiRobot
    halt: str | None
    observations: dict[str, int]  # what the camera stream delivered, by kind
    faults: dict[str, int]  # what the network fault plan did
    # Per closed cycle, as the robot executed it: the camera's commanded motion (mm; zero in a
    # late cycle, HOLDON = 0) and whether the cycle was late.
    robot_camera_mm: np.ndarray
    late: np.ndarray

    @property
    def cycles(self) -> int:
        return self.robot.answered + self.robot.late

    @property
    def late_ipocs(self) -> frozenset[str]:
        setup = self.robot.setup
        return frozenset(
            str(setup.ipoc_start + setup.ipoc_step * k) for k in np.flatnonzero(self.late)
        )


def run_pure_loop(
    settings: Settings,
    duration_s: float,
    camera: Camera,
    network: FaultConfig = NO_FAULTS,
) -> PureRun:
    tau = settings.control.cycle_s
    argv = emulator_command(0, duration_s, Path("."), tau, settings.rsi.correction_frame)[3:]
    emu_cfg, _ = config_from_args(build_parser().parse_args(argv))
    model = RobotModel(emu_cfg.robot)
    robot = RsiRobot(emu_cfg.rsi, model, model.start())
    if network.reorder_packets or network.delay_answers_s:
        raise ValueError("reordering and delays need the emulator's socket edge (UDP)")
    plan = FaultPlan(network)
    core = ServiceCore(settings, records=collections.deque())
    mount = settings.camera.mount.matrix()
    hole = paper_scenario.hole_in_base()
    rng = np.random.default_rng(camera.seed)
    faults = camera.faults
    pending: collections.deque[tuple[float, float, bool, np.ndarray | None, float]] = (
        collections.deque()
    )
    delivered: collections.Counter[str] = collections.Counter()
    outliers_left = 0
    outlier_times = sorted(faults.outliers_at)
    frame_period_s = 1.0 / camera.fps
    next_frame_s = 0.0
    low_quality_count = 0
    packet = robot.open_packet()
    halt = None
    robot_camera_mm: list[float] = []
    late: list[bool] = []
    cycles = round(duration_s / tau)
    for k in range(cycles):
        now_s = k * tau
        # The camera: capture from the robot's actual pose as this packet reports it.
        if now_s >= next_frame_s - 1e-12:
            next_frame_s += frame_period_s
            if not _inside(faults.blackout, now_s):
                t_cam_hole = invert(robot.state.t_act @ mount) @ hole
                t_cam_hole = t_cam_hole @ _noise(rng, camera.noise_m, camera.noise_deg)
                quality = 0.9
                if _inside(faults.low_quality, now_s):
                    low_quality_count += 1
                    if low_quality_count % faults.low_quality_every == 0:
                        quality = 0.3
                if outlier_times and now_s >= outlier_times[0]:
                    outlier_times.pop(0)
                    outliers_left = faults.outlier_burst
                if outliers_left:
                    outliers_left -= 1
                    t_cam_hole = make_transform(np.eye(3), faults.outlier_offset_m) @ t_cam_hole
                pending.append((now_s + camera.latency_s, now_s, True, t_cam_hole, quality))
        while pending and pending[0][0] <= now_s:
            _, capture_s, found, t_cam_hole, quality = pending.popleft()
            delivered[core.on_observation(capture_s, found, t_cam_hole, quality)] += 1
        action = plan.outbound(k)
        if action != "drop":
            robot.sent(k, now_s)
            for copy in range(2 if action == "duplicate" else 1):
                reply = core.on_datagram(packet, now_s + copy * 1e-5)
                if reply is not None and plan.inbound(k) is not None:
                    robot.on_datagram(reply.payload, now_s + 1e-4)
        t_cmd = robot.state.t_cmd
        robot.prepare()
        result = robot.close_cycle()
        if result.halt is not None:
            halt = result.halt.kind
            break
        assert result.packet is not None
        packet = result.packet
        moved = invert(t_cmd @ mount) @ (robot.state.t_cmd @ mount)
        robot_camera_mm.append(float(np.linalg.norm(moved[:3, 3])) * 1e3)
        late.append(result.record.late)
    return PureRun(
        core,
        robot,
        halt,
        dict(delivered),
        dict(plan.counts),
        np.array(robot_camera_mm),
        np.array(late, dtype=bool),
    )


def _inside(window: tuple[float, float] | None, t_s: float) -> bool:
    return window is not None and window[0] <= t_s < window[1]


def _noise(rng: np.random.Generator, sigma_m: float, sigma_deg: float) -> np.ndarray:
    rotvec = rng.normal(0.0, math.radians(sigma_deg), 3)
    return make_transform(rotvec_to_matrix(rotvec), rng.normal(0.0, sigma_m, 3))
