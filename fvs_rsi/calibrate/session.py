"""The calibration's run over RSI: the scan's through-RSI machinery (fvs_rsi/scan/serve.py)
moves the camera through the calibration poses, and every detection made there, once the robot
is still, becomes an observation for the solver: the RIst at its capture and the hole's centre
and axis in the camera frame.

At each pose the scan waits until the servo's |e| has stayed below ``[scan] settle_m`` (the
hole is held in BASE, so |e| is the robot's own distance to the pose, free of camera noise);
each frame is then kept only if the TCP had not moved more than ``STILL_MM`` / ``STILL_DEG``
over the ``STILL_WINDOW_S`` before its capture: a frame taken while the robot still creeps
would pair a view with a pose it was not taken from if the capture time is off.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fvs_rsi.calibrate.poses import PoseList
from fvs_rsi.calibrate.solve import Observation
from fvs_rsi.config import ScanConfig, Settings
from fvs_rsi.logs import LogFormat
from fvs_rsi.pose import rotation_angle_deg
from fvs_rsi.scan.grid import Viewpoint
from fvs_rsi.scan.robot_watch import RobotWatch
from fvs_rsi.scan.serve import serve_scan
from fvs_rsi.scan.through_rsi import ProgressCallback, RsiScanResult
from fvs_rsi.scan.workspace import TcpCheck
from fvs_rsi.service.runner import Service
from fvs_rsi.vision.observation import HoleObservation

STILL_WINDOW_S = 0.05
STILL_MM = 0.1
STILL_DEG = 0.01
_HISTORY_TOLERANCE_S = 0.012  # a capture time this far outside the RIst history is not used


@dataclass
class Collector:
    """The scan's attempt callback: keeps the good detections made while the robot was still,
    with the RIst at their capture."""

    min_quality: float
    observations: list[Observation] = field(default_factory=list)
    frames: int = 0  # attempts seen (found or not)
    moving: int = 0  # good detections left out: the robot was still moving

    def __call__(self, obs: HoleObservation, watch: RobotWatch) -> bool:
        """Whether the frame counts as an attempt at the pose: not when the robot was still
        moving at its capture (the scan then waits for a frame taken at rest)."""
        self.frames += 1
        at = watch.tcp_at(obs.capture_time_s, _HISTORY_TOLERANCE_S)
        t_cam_hole = obs.t_cam_hole
        if not (obs.found and obs.quality >= self.min_quality) or at is None or t_cam_hole is None:
            return True
        before = watch.tcp_at(obs.capture_time_s - STILL_WINDOW_S, _HISTORY_TOLERANCE_S)
        if not still(before, at):
            self.moving += 1
            return False
        centre, axis = t_cam_hole[:3, 3].copy(), t_cam_hole[:3, 2].copy()
        self.observations.append(Observation(at, centre, axis))
        return True


@dataclass
class CalibrationRun:
    observations: list[Observation]
    frames: int  # attempts made at the poses (found or not)
    moving: int  # good detections left out because the robot was still moving
    scan: RsiScanResult
    service: Service
    emulator_exit_code: int | None


def still(before: np.ndarray | None, at: np.ndarray) -> bool:
    """Whether the TCP moved less than STILL_MM and STILL_DEG from ``before`` to ``at``."""
    if before is None:
        return False
    moved_mm = float(np.linalg.norm(at[:3, 3] - before[:3, 3])) * 1e3
    return moved_mm <= STILL_MM and rotation_angle_deg(at[:3, :3] @ before[:3, :3].T) <= STILL_DEG


async def serve_calibration(
    settings: Settings,
    viewpoints: Sequence[Viewpoint],
    frames: int,
    out: Path,
    robot_start: np.ndarray | None,
    log_format: LogFormat,
    on_progress: ProgressCallback | None,
    connect_timeout_s: float,
    checks: Sequence[TcpCheck],
) -> CalibrationRun:
    """Serve RSI and move through ``viewpoints``; ``robot_start``: start the bundled emulator
    there (T_base_tcp), None: wait for an external robot."""
    scan = ScanConfig.model_validate({**settings.scan.model_dump(), "frames": frames})
    collector = Collector(settings.vision.min_quality)
    result, service, code = await serve_scan(
        settings,
        PoseList(tuple(viewpoints)),
        scan,
        out,
        robot_start,
        log_format,
        on_progress,
        connect_timeout_s,
        checks,
        None,
        on_attempt=collector,
    )
    return CalibrationRun(
        collector.observations, collector.frames, collector.moving, result, service, code
    )
