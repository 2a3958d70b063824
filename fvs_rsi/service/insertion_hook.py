"""The insertion task (issue #16) riding on the service core's servo cycle.

The core calls two methods per new cycle, and nothing here goes around its chain (supervisor,
the fit into v_max·τ / w_max·τ, the smoother, the POSCORR envelope, the last check):

- ``see`` right after fusion: the task's faults (the service stopping for its own reasons ends
  it), blind travel on the BASE-fused estimate — in insert, dwell and retract a pose older than
  ``[vision] max_age_s`` is not a doubt (the D435 sees nothing nearer than about 0.3 m; the hole
  does not move in BASE) as long as the tip has travelled at most ``blind_max_m`` since the last
  fresh frame — and the hole frozen after an abort for a jump (retract along the old one);
  in aligned, each new frame's BASE estimate goes to the lock (control/insertion_lock.py); and
  the waits before moving in that ran out (control/insertion.py: here, because ``step`` is not
  called while there is no hole pose at all);
- ``step`` instead of ``servo.step``: the phase machine (control/insertion.py) advances, the
  tip's path along the hole axis (control/insertion_path.py) gives the feedforward, and the
  servo is stepped on the locked hole (once there is one) untwisted and shifted by the path
  (servo_goal) (control/insertion_geometry.py), so its β-limited corrections keep the tool's
  axis on the hole's while the tip moves. The measured pose still decides the aborts (lateral,
  axis, a jump): the close frames check the lock, they do not steer. Done: a soft stop through
  the supervisor (ramp, then Stop = 1).

Before the first move in, the planned path (standoff → depth, plus braking) is checked against
the POSCORR envelope by the core's own mirror (``fits``); the way back ends where it started.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from fvs_rsi.config import (
    ControlConfig,
    InsertionConfig,
    SafetyConfig,
    TargetConfig,
    VisionConfig,
    targets_agree,
)
from fvs_rsi.control.features import desired_transform
from fvs_rsi.control.fusion import FusedPose
from fvs_rsi.control.insertion import InsertionMachine, Measure, Phase, is_moving
from fvs_rsi.control.insertion_geometry import servo_goal, tip_in_hole
from fvs_rsi.control.insertion_lock import HoleLock
from fvs_rsi.control.insertion_path import AxisPath
from fvs_rsi.control.servo import FeatureServo, ServoStep
from fvs_rsi.control.supervisor import State, Supervisor
from fvs_rsi.pose import invert

# The path accelerates at this share of [safety] decel: the servo's own corrections ride on
# the same step, and the smoother bounds the change of the sum by decel·τ².
_PATH_ACCEL_SHARE = 0.5


class InsertionHook:
    def __init__(
        self,
        cfg: InsertionConfig,
        control: ControlConfig,
        safety: SafetyConfig,
        vision: VisionConfig,
        target: TargetConfig,
        supervisor: Supervisor,
    ) -> None:
        if not targets_agree(target, cfg.target()):
            raise ValueError("[target] must be the one [insertion] tool and standoff_m imply")
        self._args = (cfg, control, safety, vision, target, supervisor)
        self.cfg = cfg
        self.machine = InsertionMachine(cfg)
        self.path = AxisPath(cfg.speed_m_s, _PATH_ACCEL_SHARE * safety.decel, control.cycle_s)
        self._supervisor = supervisor
        self._max_age_s = vision.max_age_s
        self._t_cam_tool = cfg.tool_matrix()
        self._r_des = desired_transform(target)[:3, :3]
        self._full_m = cfg.standoff_m + cfg.depth_m
        self._stop_sent = False
        self._held: np.ndarray | None = None  # T_base_hole frozen by an abort for a jump
        # (T_base_cam, T_cam_hole) driven on last cycle and this one: their product, T_base_hole,
        # is only needed when the estimate jumps.
        self._last_driven: tuple[np.ndarray, np.ndarray] | None = None
        self._driven: tuple[np.ndarray, np.ndarray] | None = None
        self._anchor: np.ndarray | None = None  # the tip in BASE at the last fresh pose
        self._lock = HoleLock(
            cfg.lock_frames,
            cfg.lock_max_frames,
            cfg.lock_error_mm,
            cfg.lock_error_deg,
            cfg.lock_outlier_mm,
            cfg.aligned_deg,
            smoothing_frames=vision.average_frames if vision.fusion == "base" else 1,
        )
        self._steer: np.ndarray | None = None  # the locked hole in camera, this cycle
        self._age_s: float | None = None  # the last cycle's pose age: a drop is a new frame
        self.blind_m = 0.0
        self.max_blind_m = 0.0
        self.max_lateral_mm = 0.0
        self.max_axis_deg = 0.0
        self.depth_m = -cfg.standoff_m  # believed tip depth past the wall surface
        self.max_depth_m = -math.inf
        self.last_lateral_mm = math.nan

    def session_restarted(self, now_s: float) -> InsertionHook:
        """The hook for the new RSI session: this one, its task aborting into a retract when
        the tool was on its way in (control/insertion.py), or a new task's when this one ended
        with the tool out. A task a hard fault ended inside the hole keeps sending Stop."""
        if self.machine.session_restarted(now_s):
            return InsertionHook(*self._args)
        self._stop_sent = False  # done: the new session is stopped again, with the reason
        return self

    @property
    def phase(self) -> Phase:
        return self.machine.phase

    def see(self, now_s: float, fused: FusedPose, t_base_cam: np.ndarray) -> FusedPose:
        """The fused pose as the task uses it this cycle (see the module docstring)."""
        if self._supervisor.state in (State.STOPPING, State.STOPPED) and not self._stop_sent:
            self.machine.fault(now_s, self._supervisor.reason or "the service stopped")
            self._stop_sent = True
        self.machine.expire(now_s)  # here: step() is not called while there is no hole pose
        self._stop_when_done()
        tip = t_base_cam[:3, :3] @ self._t_cam_tool[:3, 3] + t_base_cam[:3, 3]
        fresh = fused.age_s is not None and fused.age_s <= self._max_age_s
        if fresh or self._anchor is None:
            self._anchor = tip
        self.blind_m = 0.0 if fresh else float(np.linalg.norm(tip - self._anchor))
        self._take_frame(fused, t_base_cam)
        if self._held is not None:
            return FusedPose.of_matrix(invert(t_base_cam) @ self._held, None, fused.age_s)
        t_cam_hole = fused.t_cam_hole
        if t_cam_hole is None:
            return fused
        self._driven = (t_base_cam, t_cam_hole)
        if is_moving(self.machine.phase) and not fresh:
            self.max_blind_m = max(self.max_blind_m, self.blind_m)
            return FusedPose(fused.cam_hole, None, fused.age_s, fused.base_hole)  # blind, BASE
        return fused

    def step(
        self,
        servo: FeatureServo,
        now_s: float,
        t_cam_hole: np.ndarray,
        doubt: str | None,
        hole_doubt: str | None,
        fits: Callable[[np.ndarray], bool],
    ) -> tuple[ServoStep, str | None]:
        """The servo's step for this cycle and the new-hole doubt left for the supervisor."""
        moving = is_moving(self.machine.phase)
        jumped = moving and hole_doubt is not None and self._held is None
        if moving:
            hole_doubt = None  # in the hole a jump aborts (below), it does not stop-and-resettle
        lateral_m, axis_deg, depth_m = tip_in_hole(t_cam_hole, self._t_cam_tool)
        lateral_mm = lateral_m * 1e3
        self.depth_m, self.last_lateral_mm = depth_m, lateral_mm
        locked = self._steer is not None
        steer = t_cam_hole if self._held is not None or self._steer is None else self._steer
        due = self.machine.insert_due(now_s) and locked
        measure = Measure(
            trusted=doubt is None,
            lateral_mm=lateral_mm,
            axis_deg=axis_deg,
            at_goal=self.path.at(self._goal_m(self.machine.phase)),
            hole_jumped=jumped,
            blind_m=self.blind_m,
            # Straight in to the depth plus a full-speed braking distance, from here.
            path_fits=not due or fits((self._full_m + self.path.braking_m) * steer[:3, 2]),
            hole_locked=locked,
        )
        phase = self.machine.update(now_s, measure)
        if jumped and self._last_driven is not None:
            t_base_cam, t_cam_hole_before = self._last_driven
            # Retract along the hole we went into: the lock, or the last estimate before the jump.
            held = self._lock.locked
            self._held = t_base_cam @ t_cam_hole_before if held is None else held
        elif not jumped:
            self._last_driven = self._driven
        if is_moving(phase) and doubt is None:
            self.max_lateral_mm = max(self.max_lateral_mm, lateral_mm)
            self.max_axis_deg = max(self.max_axis_deg, axis_deg)
            self.max_depth_m = max(self.max_depth_m, depth_m)
        self._stop_when_done()
        ds_m = self.path.advance(self._goal_m(phase), go=doubt is None and is_moving(phase))
        step = servo.step(servo_goal(steer, self._r_des, self.path.s))
        if step.dp is not None and ds_m != 0.0:
            # Feedforward: the camera moves with the tip along the hole axis (its z in camera).
            ax, ay, az = steer[:3, 2].tolist()
            x, y, z = step.dp
            dp = (x + ds_m * ax, y + ds_m * ay, z + ds_m * az)
            step = ServoStep(step.error, dp, step.drot, step.newton, step.problem)
        return step, hole_doubt

    def estr(self, message: str | None) -> str:
        """The answer's EStr: the supervisor's message if it has one, else the phase."""
        if message is not None:
            return message
        why = self.machine.reason
        return f"insertion {self.machine.phase.value}" + (f" (aborting: {why})" if why else "")

    def summary(self, now_s: float) -> dict[str, Any]:
        """What the service believes of the task (the demo adds the ground truth)."""
        m = self.machine
        reason = m.reason or m.hard_fault
        if m.phase is not Phase.DONE and reason is None:
            reason = f"run ended in phase {m.phase.value}"
        if reason is None:
            result = "inserted"
        else:
            result = "aborted" if m.started or m.reason else "not_started"
        return {
            "result": result,
            "reason": reason,
            "phase": m.phase.value,
            "believed_depth_reached_m": _r(self.max_depth_m if m.started else None, 4),
            "believed_max_lateral_error_mm": _r(self.max_lateral_mm, 3),
            "believed_max_axis_error_deg": _r(self.max_axis_deg, 3),
            "blind_travel_m": _r(self.max_blind_m, 4),
            # The frames the hole was locked on (None: not locked): the camera's noise decides.
            "lock_frames": None if self._lock.locked is None else self._lock.frames,
            "time_s": m.time_s(now_s),
        }

    def _take_frame(self, fused: FusedPose, t_base_cam: np.ndarray) -> None:
        """Feed the lock with each new trusted frame's BASE estimate while aligned at the
        standoff (the robot left the band: start again), and put the lock in camera."""
        age_s, before_s = fused.age_s, self._age_s
        self._age_s = age_s
        phase = self.machine.phase
        if phase is Phase.APPROACH:
            self._lock.clear()
        elif (
            phase is Phase.ALIGNED
            and fused.t_cam_hole is not None
            and fused.doubt is None
            and age_s is not None
            and (before_s is None or age_s < before_s)
        ):
            self._lock.add(t_base_cam @ fused.t_cam_hole)
        locked = self._lock.locked
        self._steer = None if locked is None else invert(t_base_cam) @ locked

    def _goal_m(self, phase: Phase) -> float:
        return self._full_m if phase in (Phase.INSERT, Phase.DWELL) else 0.0

    def _stop_when_done(self) -> None:
        """The task is over: a soft stop through the supervisor (ramp, then Stop = 1), once."""
        if self.machine.phase is Phase.DONE and not self._stop_sent:
            self._supervisor.request_stop(self._done_message())
            self._stop_sent = True

    def _done_message(self) -> str:
        m = self.machine
        if m.hard_fault is not None:
            return f"insertion ended by a fault, the tool may be in the hole: {m.hard_fault}"
        return f"insertion aborted: {m.reason}" if m.reason else "insertion done"


def _r(value: float | None, nd: int) -> float | None:
    return None if value is None or not math.isfinite(value) else round(value, nd)
