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

from fvs_rsi.pose import abc_to_matrix, make_transform

CorrectionFrame = Literal["base", "tool"]


def apply_relative_correction(
    t_base_tcp: np.ndarray,
    dp_m: Sequence[float] | np.ndarray,
    dabc_deg: Sequence[float] | np.ndarray,
    frame: CorrectionFrame,
) -> np.ndarray:
    """The TCP pose after one #RELATIVE increment (Δp in metres, ΔA ΔB ΔC in degrees)."""
    d_rot = abc_to_matrix(float(dabc_deg[0]), float(dabc_deg[1]), float(dabc_deg[2]))
    if frame == "base":
        return make_transform(d_rot @ t_base_tcp[:3, :3], t_base_tcp[:3, 3] + np.asarray(dp_m))
    if frame == "tool":
        return t_base_tcp @ make_transform(d_rot, dp_m)
    raise ValueError(f"unknown correction frame {frame!r}")
