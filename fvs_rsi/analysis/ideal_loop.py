"""The servo's loop closed in-process on an ideal robot and ideal measurements.

Every cycle τ: the camera sees the hole exactly (T_cam_hole from the robot's pose, the mount and
the hole's pose in BASE), the servo steps, the step becomes an RKorr increment in the configured
frame (correction.py) and the robot applies exactly that (rkorr.py), with no lag and no noise.
So the camera moves exactly by the commanded step: this is the paper's control law alone, the
reference the emulator demo is compared with.

The robot's placement in the world does not change the result (the servo only sees
T_cam_hole): the hole sits at ``[vision.synthetic] hole`` and the TCP starts where the camera,
through ``[camera.mount]``, sees the hole at the given start pose. Going through the RKorr
conversion and back checks the whole chain the service runs, to rounding. With ``[vision.synthetic]
mount`` set, the camera truly sits there (it sees, and starts, through that mount) while the
steps become TCP corrections through ``[camera.mount]``: a calibration error, noise-free.
"""

from __future__ import annotations

import numpy as np

from fvs_rsi.analysis.trajectory_io import Trajectory
from fvs_rsi.config import Settings
from fvs_rsi.control.correction import camera_step_to_rkorr
from fvs_rsi.control.rkorr import apply_relative_correction
from fvs_rsi.control.servo import FeatureServo
from fvs_rsi.errors import FvsRsiError
from fvs_rsi.pose import invert


class ServoRefused(FvsRsiError):
    """The servo gave no step (e.g. a target the start pose cannot be servoed to)."""


def run_ideal_loop(
    settings: Settings, t_cam_hole_start: np.ndarray, duration_s: float
) -> Trajectory:
    """Samples at t = 0, τ, …, duration: the pose seen, e, and the step sent from it."""
    ctl = settings.control
    servo = FeatureServo(ctl, settings.target)
    mount = settings.camera.mount.matrix()
    true_mount = (settings.vision.synthetic.mount or settings.camera.mount).matrix()
    frame = settings.rsi.correction_frame
    t_base_hole = settings.vision.synthetic.hole.matrix()
    t_base_tcp = t_base_hole @ invert(t_cam_hole_start) @ invert(true_mount)
    n = round(duration_s / ctl.cycle_s) + 1
    times = np.arange(n) * ctl.cycle_s
    poses, errors, steps = [], [], []
    for t_s in times:
        t_cam_hole = invert(t_base_tcp @ true_mount) @ t_base_hole
        step = servo.step(t_cam_hole)
        if step.dp_m is None or step.drot_rad is None:
            raise ServoRefused(f"the servo gave no step at t = {t_s:.3f} s: {step.problem}")
        poses.append(t_cam_hole)
        errors.append(step.error)
        steps.append((*(step.dp_m * 1e3), *np.degrees(step.drot_rad)))
        dxyz_mm, dabc_deg = camera_step_to_rkorr(step.dp_m, step.drot_rad, t_base_tcp, mount, frame)
        t_base_tcp = apply_relative_correction(
            t_base_tcp, np.array(dxyz_mm) * 1e-3, dabc_deg, frame
        )
    return Trajectory.from_poses(times, poses, errors, steps, servo.t_des)
