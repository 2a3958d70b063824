"""What a KUKA #RELATIVE RKorr increment does to the TCP pose (the semantics this project uses).

RKorr carries X Y Z (mm on the wire, metres here) and A B C (degrees, R(A,B,C) = Rz·Ry·Rx):
- BASE (RefCorrSys Base): p <- p + Δp and R <- R(ΔA,ΔB,ΔC)·R, i.e. the TCP translates along the
  base axes and rotates about base-parallel axes through the TCP itself (not about the base
  origin);
- TOOL (RefCorrSys Tool): T <- T·T(Δ), i.e. translation and rotation expressed in the current TCP
  frame.
The emulator applies exactly this, and the servo's step-to-RKorr conversion inverts exactly this.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from fvs_rsi import rot3
from fvs_rsi.rot3 import Rot, Vec3

CorrectionFrame = Literal["base", "tool"]


def apply_correction(
    rot: Rot, p_m: Vec3, dp_m: Vec3, dabc_deg: Vec3, frame: CorrectionFrame
) -> tuple[Rot, Vec3]:
    """The pose (rotation, position in metres) after one #RELATIVE increment, on floats."""
    return apply_increment(rot, p_m, dp_m, rot3.from_abc_deg(*dabc_deg), frame)


def apply_increment(
    rot: Rot, p_m: Vec3, dp_m: Vec3, d_rot: Rot, frame: CorrectionFrame
) -> tuple[Rot, Vec3]:
    """``apply_correction`` with the increment's rotation R(ΔA, ΔB, ΔC) already built (the
    service builds it once a cycle for the last check and reuses it here)."""
    if frame == "base":
        return rot3.mul(d_rot, rot), (p_m[0] + dp_m[0], p_m[1] + dp_m[1], p_m[2] + dp_m[2])
    if frame == "tool":
        qx, qy, qz = rot3.rotate(rot, dp_m)
        return rot3.mul(rot, d_rot), (p_m[0] + qx, p_m[1] + qy, p_m[2] + qz)
    raise ValueError(f"unknown correction frame {frame!r}")


def apply_relative_correction(
    t_base_tcp: np.ndarray,
    dp_m: Sequence[float] | np.ndarray,
    dabc_deg: Sequence[float] | np.ndarray,
    frame: CorrectionFrame,
) -> np.ndarray:
    """The TCP pose after one #RELATIVE increment (Δp in metres, ΔA ΔB ΔC in degrees)."""
    rot, p = rot3.of_rows(np.asarray(t_base_tcp, dtype=float).tolist())
    d = [float(v) for v in dp_m]
    abc = [float(v) for v in dabc_deg]
    rot, p = apply_correction(rot, p, (d[0], d[1], d[2]), (abc[0], abc[1], abc[2]), frame)
    return np.array(rot3.transform_rows(rot, p))
