"""From the servo's camera-frame step to the robot's #RELATIVE RKorr increment (BASE or TOOL).

The exact inverse of ``fvs_rsi.control.rkorr.apply_relative_correction``. With the TCP pose T
(RIst, in BASE), the camera mount M = T_tcp_cam and the step S = T_cam_cam' = [Rot(ω), t], the
camera must go from T·M to T·M·S, so the TCP must go to

    T' = T·M·S·M⁻¹,   M·S·M⁻¹ = [Rot(R_M·ω),  R_M·t + (I − Rot(R_M·ω))·t_M].

- TOOL (T <- T·T(Δ)): Δ = M·S·M⁻¹, so R_Δ = Rot(R_M·ω) and Δp = R_M·t + (I − R_Δ)·t_M.
- BASE (p <- p + Δp, R <- R_Δ·R): R_Δ = R_T·Rot(R_M·ω)·R_Tᵀ = Rot(R_base_cam·ω) and
  Δp = R_base_cam·t + (I − R_Δ)·(R_T·t_M).

One formula for both, with F the rotation to the correction frame (R_M for TOOL, R_base_cam for
BASE) and ℓ the TCP-to-camera lever arm in that frame (t_M, R_T·t_M):

    R_Δ = Rot(F·ω),   Δp = F·t + ℓ − R_Δ·ℓ.

The TCP rotates about itself, which would swing the camera on its lever arm by (R_Δ − I)·ℓ; the
translation takes that swing back out, so the camera turns about its own origin as commanded.
A B C are read off R_Δ (no Euler-angle arithmetic), so the result is exact for any step, any
mount and any TCP orientation, gimbal lock of the TCP included.
"""

from __future__ import annotations

import numpy as np

from fvs_rsi import rot3
from fvs_rsi.control.features import Vec3
from fvs_rsi.control.rkorr import CorrectionFrame
from fvs_rsi.rot3 import Rot


def correction_frame(
    r_base_tcp: Rot, r_tcp_cam: Rot, t_tcp_cam: Vec3, frame: CorrectionFrame
) -> tuple[Rot, Vec3]:
    """F and ℓ of the formula above for this cycle's TCP orientation (floats): the rotation
    from the camera frame to the correction frame, and the TCP-to-camera lever in it (metres).
    Computed once per cycle; every conversion of the cycle reuses them."""
    if frame == "base":
        return rot3.mul(r_base_tcp, r_tcp_cam), rot3.rotate(r_base_tcp, t_tcp_cam)
    if frame == "tool":
        return r_tcp_cam, t_tcp_cam
    raise ValueError(f"unknown correction frame {frame!r}")


def step_to_rkorr(dp_m: Vec3, drot_rad: Vec3, to_frame: Rot, lever: Vec3) -> tuple[Vec3, Vec3]:
    """The RKorr increment ((X, Y, Z) mm, (A, B, C) deg) of the camera step, with F and ℓ from
    ``correction_frame``: R_Δ = Rot(F·ω), Δp = F·t + ℓ − R_Δ·ℓ. Plain floats (the 4 ms path)."""
    # The three products F·ω, F·t and R_Δ·ℓ written out (rot3.rotate's floats, in its order):
    # this runs once or twice a packet, and three calls fewer are some 1,500 instructions.
    f00, f01, f02, f10, f11, f12, f20, f21, f22 = to_frame
    wx, wy, wz = drot_rad
    r_delta = rot3.from_rotvec(
        f00 * wx + f01 * wy + f02 * wz,
        f10 * wx + f11 * wy + f12 * wz,
        f20 * wx + f21 * wy + f22 * wz,
    )
    tx, ty, tz = dp_m
    lx, ly, lz = lever
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r_delta
    dxyz = (
        ((f00 * tx + f01 * ty + f02 * tz) + lx - (r00 * lx + r01 * ly + r02 * lz)) * 1e3,
        ((f10 * tx + f11 * ty + f12 * tz) + ly - (r10 * lx + r11 * ly + r12 * lz)) * 1e3,
        ((f20 * tx + f21 * ty + f22 * tz) + lz - (r20 * lx + r21 * ly + r22 * lz)) * 1e3,
    )
    return dxyz, rot3.to_abc_deg(r_delta)


def camera_step_to_rkorr(
    dp_m: np.ndarray,
    drot_rad: np.ndarray,
    t_base_tcp: np.ndarray,
    t_tcp_cam: np.ndarray,
    frame: CorrectionFrame,
) -> tuple[Vec3, Vec3]:
    """The RKorr increment ((X, Y, Z) mm, (A, B, C) deg) that moves the camera by the step
    T_cam_cam' = [rotvec_to_matrix(drot_rad), dp_m] (metres, radians, current camera frame)."""
    r_tcp_cam, lever_tcp = rot3.of_rows(np.asarray(t_tcp_cam, dtype=float).tolist())
    r_base_tcp = rot3.of_rows(np.asarray(t_base_tcp, dtype=float).tolist())[0]
    to_frame, lever = correction_frame(r_base_tcp, r_tcp_cam, lever_tcp, frame)
    dp = np.asarray(dp_m, dtype=float).tolist()
    drot = np.asarray(drot_rad, dtype=float).tolist()
    return step_to_rkorr((dp[0], dp[1], dp[2]), (drot[0], drot[1], drot[2]), to_frame, lever)
