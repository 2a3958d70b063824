"""The KR 120's motion under RSI Cartesian correction, one interpolation cycle at a time (pure:
no clock, the cycle time is an argument).

Per cycle: POSCORR turns the RKorr into the commanded TCP pose (RSol, in BASE), the inverse
kinematics turn that into commanded axes (ASPos, seeded from the previous ones), the commanded
step is checked against the axis software limits, the axis speeds and the Cartesian TCP speed
(T1: 250 mm/s), and the servos (dead time + first-order lag) move the actual axes (AIPos),
whose forward kinematics give RIst. Any violation is a MotionFault naming the axis or limit;
the caller stops RSI on it, as the controller would.

Frames: T_root_base (--base: the active base in the robot root), T_flange_tool (--tool: the
active tool in KUKA's flange frame, X out of the flange). RIst/RSol are the TCP in the base:
T_base_tcp = T_root_base⁻¹ · FK(axes) · T_flange_tool. Metres and degrees.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from fvs_rsi.errors import FvsRsiError
from fvs_rsi.pose import invert, rotation_angle_deg
from sim.kr120 import Kr120
from sim.poscorr import Poscorr
from sim.servo_lag import Axes, LagState, ServoLag

# Lower arm 20° forward of vertical, upper arm 20° below horizontal, A5 levelling the flange:
# the flange points along base +X, horizontal, 40° away from the wrist singularity (A5 = 0)
# and far from every axis limit.
DEFAULT_START_AXES_DEG: Axes = (0.0, -70.0, 110.0, 0.0, -40.0, 0.0)

FaultKind = Literal["axis_range", "axis_speed", "tcp_speed", "poscorrmon", "unreachable"]


class StartError(FvsRsiError, ValueError):
    """The start pose or axes cannot be taken (out of reach or beyond an axis limit)."""


@dataclass(frozen=True, slots=True)
class MotionFault:
    kind: FaultKind
    axis: str | None  # "A1".."A6" for axis faults
    message: str


@dataclass(frozen=True, slots=True)
class MotionState:
    """The robot after a cycle. Poses are T_base_tcp (metres)."""

    t_start: np.ndarray  # commanded pose at RSI start: #ABSOLUTE offsets and the limits refer to it
    t_cmd: np.ndarray  # RSol
    axes_cmd_deg: Axes  # ASPos
    lag: LagState  # lag.actual = AIPos
    t_act: np.ndarray  # RIst
    step_m: float = 0.0  # commanded TCP translation this cycle
    step_deg: float = 0.0  # commanded TCP rotation angle this cycle
    clamped_trans: bool = False  # POSCORR limits bounded the correction this cycle
    clamped_rot: bool = False

    @property
    def axes_act_deg(self) -> Axes:
        return self.lag.actual


@dataclass(frozen=True)
class RobotConfig:
    arm: Kr120 = field(default_factory=Kr120)
    t_root_base: np.ndarray = field(default_factory=lambda: np.eye(4))
    t_flange_tool: np.ndarray = field(default_factory=lambda: np.eye(4))
    start_axes_deg: Axes = DEFAULT_START_AXES_DEG
    # When set, the start TCP pose in the base (T_base_tcp, metres); start_axes_deg then only
    # seeds the inverse kinematics (picks the arm configuration).
    start_pose: np.ndarray | None = None
    poscorr: Poscorr = field(default_factory=Poscorr)
    lag: ServoLag = field(default_factory=ServoLag)
    max_tcp_speed_m_s: float = 0.25  # T1


class RobotModel:
    def __init__(self, cfg: RobotConfig) -> None:
        self.cfg = cfg
        self._t_base_root = invert(cfg.t_root_base)
        self._t_tool_flange = invert(cfg.t_flange_tool)

    def tcp_pose(self, axes_deg: Sequence[float]) -> np.ndarray:
        """T_base_tcp for the axes."""
        return self._t_base_root @ self.cfg.arm.forward(axes_deg) @ self.cfg.t_flange_tool

    def start(self) -> MotionState:
        """The robot at rest at the configured start; StartError when it cannot be there."""
        cfg = self.cfg
        axes = tuple(float(v) for v in cfg.start_axes_deg)
        if len(axes) != 6 or not all(math.isfinite(v) for v in axes):
            raise StartError("start axes: need six finite values A1..A6")
        if cfg.start_pose is not None:
            flange = cfg.t_root_base @ cfg.start_pose @ self._t_tool_flange
            solved = cfg.arm.inverse(flange, axes)
            if solved is None:
                raise StartError("start pose is out of reach of the KR 120 R2500 (no IK solution)")
            axes = solved
        for q, ax in zip(axes, cfg.arm.axes, strict=True):
            if not ax.min_deg <= q <= ax.max_deg:
                raise StartError(
                    f"start needs {ax.name} = {q:.2f} deg, outside its range "
                    f"{ax.min_deg:g}..{ax.max_deg:g} deg"
                )
        t_tcp = self.tcp_pose(axes)
        return MotionState(
            t_start=t_tcp,
            t_cmd=t_tcp,
            axes_cmd_deg=axes,
            lag=cfg.lag.initial(axes),
            t_act=t_tcp,
        )

    def step(
        self,
        state: MotionState,
        dp_m: Sequence[float],
        dabc_deg: Sequence[float],
        dt_s: float,
    ) -> MotionState | MotionFault:
        """One cycle of dt_s with this cycle's RKorr (already in metres and degrees)."""
        cfg = self.cfg
        corrected = cfg.poscorr.correct(state.t_start, state.t_cmd, dp_m, dabc_deg)
        if corrected.monitor_error is not None:
            return MotionFault("poscorrmon", None, corrected.monitor_error)
        t_cmd = corrected.t_base_tcp
        step_m = float(np.linalg.norm(t_cmd[:3, 3] - state.t_cmd[:3, 3]))
        if step_m > cfg.max_tcp_speed_m_s * dt_s:
            return MotionFault(
                "tcp_speed",
                None,
                f"Cartesian TCP speed {step_m / dt_s * 1e3:.0f} mm/s exceeds the limit "
                f"{cfg.max_tcp_speed_m_s * 1e3:.0f} mm/s",
            )
        flange = cfg.t_root_base @ t_cmd @ self._t_tool_flange
        axes = cfg.arm.inverse(flange, state.axes_cmd_deg)
        if axes is None:
            return MotionFault(
                "unreachable", None, "commanded pose is out of reach of the arm (no IK solution)"
            )
        fault = self._axis_fault(axes, state.axes_cmd_deg, dt_s)
        if fault is not None:
            return fault
        lag = cfg.lag.step(state.lag, axes, dt_s)
        return MotionState(
            t_start=state.t_start,
            t_cmd=t_cmd,
            axes_cmd_deg=axes,
            lag=lag,
            t_act=self.tcp_pose(lag.actual),
            step_m=step_m,
            step_deg=rotation_angle_deg(state.t_cmd[:3, :3].T @ t_cmd[:3, :3]),
            clamped_trans=corrected.clamped_trans,
            clamped_rot=corrected.clamped_rot,
        )

    def _axis_fault(self, axes: Axes, previous: Axes, dt_s: float) -> MotionFault | None:
        for q, ax in zip(axes, self.cfg.arm.axes, strict=True):
            if not ax.min_deg <= q <= ax.max_deg:
                side, lim = ("+", ax.max_deg) if q > ax.max_deg else ("-", ax.min_deg)
                return MotionFault(
                    "axis_range",
                    ax.name,
                    f"{ax.name} software limit switch {side}: commanded {q:.2f} deg, limit "
                    f"{lim:g} deg",
                )
        for q, q0, ax in zip(axes, previous, self.cfg.arm.axes, strict=True):
            speed = abs(q - q0) / dt_s
            if speed > ax.max_speed_deg_s:
                return MotionFault(
                    "axis_speed",
                    ax.name,
                    f"{ax.name} axis speed {speed:.1f} deg/s exceeds its maximum "
                    f"{ax.max_speed_deg_s:g} deg/s",
                )
        return None

    def describe(self) -> str:
        axes = "; ".join(
            f"{ax.name} {ax.min_deg:g}..{ax.max_deg:g} deg, {ax.max_speed_deg_s:g} deg/s"
            for ax in self.cfg.arm.axes
        )
        return (
            f"{self.cfg.poscorr.describe()}\n"
            f"axes: {axes}\n"
            f"TCP speed limit {self.cfg.max_tcp_speed_m_s * 1e3:g} mm/s; {self.cfg.lag.describe()}"
        )
