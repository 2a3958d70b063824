"""The bundled calibration cell: the KR 120 emulator, the ``[vision.synthetic]`` wall and hole,
and a camera truly mounted at ``[vision.synthetic] mount`` while the service believes
``[camera.mount]`` (``fvs-rsi calibrate`` without --robot-external).

- The robot starts where the TRUE camera sees the hole from the first calibration pose: as a
  user would jog a real robot to look at the hole before calibrating. The camera is turned
  START_ROLL_DEG about its optical axis from the hole frame's x axis (base down), which with an
  optical axis along base +X keeps the flange's A B C clear of gimbal lock (B = ±90°) for the
  usual mounts; the servo does not change that roll.
- The servo's gains are raised to BUNDLED_BETA (the paper's 0.001 gives a 4 s time constant: 20
  s to settle at each pose); v_max and w_max stay the config's, so the steps stay limited.
- ``[scan] settle_m`` is tightened to BUNDLED_SETTLE_M: the robot is still at a pose.
- Real-time priority as ``fvs-rsi demo`` runs it (BUNDLED_PRIORITY), where permitted.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fvs_rsi.config import Settings, load_settings
from fvs_rsi.pose import invert, make_transform, rot_z_deg
from fvs_rsi.scan.grid import Viewpoint
from fvs_rsi.service.bundled import on_loopback
from sim.scan_cell import SyntheticViewpointCamera

BUNDLED_BETA = 0.01  # τ/β' = 0.4 s
BUNDLED_SETTLE_M = 0.0005
START_ROLL_DEG = 90.0
BUNDLED_PRIORITY = 10  # SCHED_FIFO for the service (the emulator 20) where permitted, as the demo


def calibration_settings(config: Path | None) -> Settings:
    """The config placed in the bundled cell: loopback, the synthetic camera, the gains above."""
    base = load_settings(config)
    return base.model_copy(
        update={
            "rsi": on_loopback(base.rsi, BUNDLED_PRIORITY),
            "vision": base.vision.model_copy(update={"source": "synthetic"}),
            "control": base.control.model_copy(
                update={"beta_p": BUNDLED_BETA, "beta_r": BUNDLED_BETA}
            ),
            "scan": base.scan.model_copy(
                update={"settle_m": min(base.scan.settle_m, BUNDLED_SETTLE_M)}
            ),
        }
    )


def true_mount(settings: Settings) -> np.ndarray:
    """T_tcp_cam as the synthetic camera renders it."""
    return (settings.vision.synthetic.mount or settings.camera.mount).matrix()


def true_hole(settings: Settings) -> np.ndarray:
    return SyntheticViewpointCamera(settings.vision).t_base_hole()


def robot_start(settings: Settings, first: Viewpoint) -> np.ndarray:
    """T_base_tcp that puts the true camera at ``first`` (rolled by START_ROLL_DEG)."""
    roll = make_transform(rot_z_deg(START_ROLL_DEG), (0.0, 0.0, 0.0))
    return true_hole(settings) @ first.t_hole_cam() @ roll @ invert(true_mount(settings))
