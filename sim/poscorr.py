"""The robot side of a Cartesian RSI correction: the POSCORR and POSCORRMON objects (pure).

POSCORR turns each RKorr into the commanded TCP pose and bounds the *accumulated* correction:
- #RELATIVE: each RKorr is an increment applied to the current commanded pose with
  fvs_rsi.control.rkorr.apply_relative_correction (BASE: p <- p + Δp, R <- R(ΔA,ΔB,ΔC)·R;
  TOOL: T <- T·T(Δ));
- #ABSOLUTE: RKorr is the total offset, applied the same way to the pose at RSI start.
The accumulated correction is measured in the correction frame: BASE: (p - p0, R·R0ᵀ), i.e. a
base-parallel shift and a rotation about base-parallel axes through the TCP; TOOL: T0⁻¹·T,
i.e. in the TCP frame at RSI start. LowerLim/UpperLim clamp its X Y Z componentwise and
MaxRotAngle clamps its rotation angle (about the same axis), as POSCORR does: the robot goes on,
the correction saturates and the clamp is reported. POSCORRMON watches the clamped total
(|translation| against MaxTrans, rotation angle against MaxRotAngle) and stops RSI with an
error when either is exceeded.

Lengths in metres, angles in degrees.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from fvs_rsi.config import PoscorrLimits
from fvs_rsi.control.rkorr import CorrectionFrame, apply_relative_correction
from fvs_rsi.pose import make_transform, matrix_to_rotvec, rotvec_to_matrix

CorrectionMode = Literal["relative", "absolute"]


@dataclass(frozen=True, slots=True)
class PoscorrMonitor:
    """POSCORRMON: the accumulated correction beyond these stops RSI with an error."""

    max_trans_m: float = 0.6
    max_rot_deg: float = 50.0

    def __post_init__(self) -> None:
        if not (self.max_trans_m > 0.0 and 0.0 < self.max_rot_deg <= 180.0):
            raise ValueError("POSCORRMON needs MaxTrans > 0 and 0 < MaxRotAngle <= 180 deg")


@dataclass(frozen=True, slots=True)
class CorrectedPose:
    """The commanded TCP pose after one RKorr, and what the limits did to it."""

    t_base_tcp: np.ndarray  # commanded pose (RSol), metres
    acc_trans_m: np.ndarray  # accumulated correction translation, in the correction frame
    acc_rot_deg: float  # accumulated correction rotation angle
    clamped_trans: bool  # LowerLim/UpperLim bounded this cycle's total
    clamped_rot: bool  # MaxRotAngle bounded it
    monitor_error: str | None  # POSCORRMON's message when exceeded, else None


@dataclass(frozen=True, slots=True)
class Poscorr:
    """POSCORR (mode, RefCorrSys, limits) plus POSCORRMON, as configured on the robot."""

    mode: CorrectionMode = "relative"
    frame: CorrectionFrame = "base"
    limits: PoscorrLimits = field(default_factory=PoscorrLimits)
    monitor: PoscorrMonitor = field(default_factory=PoscorrMonitor)

    def correct(
        self,
        t_start: np.ndarray,
        t_cmd: np.ndarray,
        dp_m: Sequence[float],
        dabc_deg: Sequence[float],
    ) -> CorrectedPose:
        """Apply one RKorr (dp in metres, dA dB dC in degrees) to the commanded pose t_cmd
        (#RELATIVE) or to the start pose t_start (#ABSOLUTE), then the limits."""
        origin = t_cmd if self.mode == "relative" else t_start
        wanted = apply_relative_correction(origin, dp_m, dabc_deg, self.frame)
        acc_rot, acc_p = self._accumulated(t_start, wanted)
        lo, hi = np.asarray(self.limits.lower_m), np.asarray(self.limits.upper_m)
        clamped_p = np.clip(acc_p, lo, hi)
        clamped_trans = bool(np.any(clamped_p != acc_p))
        rotvec = matrix_to_rotvec(acc_rot)
        angle_deg = math.degrees(float(np.linalg.norm(rotvec)))
        clamped_rot = angle_deg > self.limits.max_rot_deg
        if clamped_rot:
            # Same axis, angle cut to MaxRotAngle.
            rotvec = rotvec * (self.limits.max_rot_deg / angle_deg)
            acc_rot = rotvec_to_matrix(rotvec)
            angle_deg = self.limits.max_rot_deg
        if clamped_trans or clamped_rot:
            wanted = self._rebuild(t_start, acc_rot, clamped_p)
        return CorrectedPose(
            t_base_tcp=wanted,
            acc_trans_m=clamped_p,
            acc_rot_deg=angle_deg,
            clamped_trans=clamped_trans,
            clamped_rot=clamped_rot,
            monitor_error=self._monitor(clamped_p, angle_deg),
        )

    def _accumulated(self, t_start: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.frame == "base":
            return t[:3, :3] @ t_start[:3, :3].T, t[:3, 3] - t_start[:3, 3]
        r0_t = t_start[:3, :3].T
        return r0_t @ t[:3, :3], r0_t @ (t[:3, 3] - t_start[:3, 3])

    def _rebuild(self, t_start: np.ndarray, acc_rot: np.ndarray, acc_p: np.ndarray) -> np.ndarray:
        if self.frame == "base":
            return make_transform(acc_rot @ t_start[:3, :3], t_start[:3, 3] + acc_p)
        return t_start @ make_transform(acc_rot, acc_p)

    def _monitor(self, acc_p: np.ndarray, angle_deg: float) -> str | None:
        trans_m = float(np.linalg.norm(acc_p))
        if trans_m > self.monitor.max_trans_m:
            return (
                f"POSCORRMON: accumulated correction {trans_m * 1e3:.1f} mm exceeds MaxTrans "
                f"{self.monitor.max_trans_m * 1e3:.1f} mm"
            )
        if angle_deg > self.monitor.max_rot_deg:
            return (
                f"POSCORRMON: accumulated rotation {angle_deg:.2f} deg exceeds MaxRotAngle "
                f"{self.monitor.max_rot_deg:.2f} deg"
            )
        return None

    def describe(self) -> str:
        lo = ", ".join(f"{v * 1e3:g}" for v in self.limits.lower_m)
        hi = ", ".join(f"{v * 1e3:g}" for v in self.limits.upper_m)
        return (
            f"POSCORR #{self.mode.upper()} RefCorrSys {self.frame.upper()}: LowerLim X,Y,Z = "
            f"{lo} mm, UpperLim = {hi} mm, MaxRotAngle = {self.limits.max_rot_deg:g} deg; "
            f"POSCORRMON MaxTrans = {self.monitor.max_trans_m * 1e3:g} mm, "
            f"MaxRotAngle = {self.monitor.max_rot_deg:g} deg"
        )
