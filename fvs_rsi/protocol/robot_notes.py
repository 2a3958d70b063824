"""The text for the robot programmer: what to set in the signal flow so it matches fvs-rsi.

The service mirrors the robot's POSCORR limits (config [rsi.poscorr]) to stop cleanly before the
robot would clamp or fault, and writes RKorr in the frame [rsi] correction_frame names; both only
work when the robot side is set the same way, which only a person at the controller can do.
"""

from __future__ import annotations

import math

from fvs_rsi.config import RsiConfig
from fvs_rsi.protocol.ethernet_config import EthernetConfig
from fvs_rsi.protocol.krl_program import SIGNAL_FLOW

ETHERNET_TIMEOUT = 100  # late answers before RSITimeout (KSS29002); 100 in every known config
ETHERNET_PRECISION = 4  # decimals on the wire, matching the service's 4
MONITOR_MARGIN = 1.1  # POSCORRMON limits sit this far above what POSCORR can ever reach

_REF_CORR_SYS = {"base": "Base", "tool": "Tool"}


def render_robot_notes(rsi: RsiConfig, ethernet: EthernetConfig, ipo_mode: str) -> str:
    lim = rsi.poscorr
    lower_mm = [v * 1000.0 for v in lim.lower_m]
    upper_mm = [v * 1000.0 for v in lim.upper_m]
    # The largest translation POSCORR lets the accumulated correction reach: the box corner.
    reach_mm = math.sqrt(sum(max(-lo, hi) ** 2 for lo, hi in zip(lower_mm, upper_mm, strict=True)))
    mon_trans_mm = math.ceil(reach_mm * MONITOR_MARGIN)
    mon_rot_deg = math.ceil(lim.max_rot_deg * MONITOR_MARGIN)
    frame = _REF_CORR_SYS[rsi.correction_frame]
    extra = "".join(
        f"\n  out{e.indx} ({e.tag}) -> your own use (fixed value from [rsi] extra_answer)"
        for e in ethernet.receive
        if e.indx.isdigit() and int(e.indx) > 7
    )
    return f"""fvs-rsi: settings for the robot side (KUKA RSI)
================================================

Files
  RSI_EthernetConfig.xml -> C:\\KRC\\ROBOTER\\Config\\User\\Common\\SensorInterface\\
  fvs_rsi.src            -> KRC:\\R1\\Program\\
  The signal flow (RSI Visual) is named "{SIGNAL_FLOW}" (fvs_rsi.rsix on RSI 5, fvs_rsi.rsi on
  RSI 4; if your RSI version needs the extension in RSI_CREATE, add it in fvs_rsi.src).

Network (must match the service's [rsi] config)
  sensor PC IP_NUMBER = {ethernet.ip_number}, PORT = {ethernet.port}, SENTYPE = {ethernet.sentype}
  The robot sends to that address; the service answers each packet within the cycle.
  RSI wants its own network segment.

ETHERNET object
  ConfigFile = RSI_EthernetConfig.xml
  Timeout    = {ETHERNET_TIMEOUT}   (late answers before "KSS29002 ... RSITimeout")
  Precision  = {ETHERNET_PRECISION}
  Wiring:
  out1..out6 (RKorr.X .. RKorr.C) -> POSCORR CorrX, CorrY, CorrZ, CorrA, CorrB, CorrC
  out7 (Stop)                     -> STOP (Mode ExitMoveCorr): ends RSI_MOVECORR() cleanly{extra}
  HOLDON is 0 on RKorr and Stop: with #RELATIVE, HOLDON=1 would repeat the last increment in
  every missed cycle.

POSCORR object (limits on the ACCUMULATED correction; mirrored in [rsi.poscorr])
  RefCorrSys  = {frame}   ([rsi] correction_frame = "{rsi.correction_frame}")
  LowerLimX = {lower_mm[0]:.1f} mm   UpperLimX = {upper_mm[0]:.1f} mm
  LowerLimY = {lower_mm[1]:.1f} mm   UpperLimY = {upper_mm[1]:.1f} mm
  LowerLimZ = {lower_mm[2]:.1f} mm   UpperLimZ = {upper_mm[2]:.1f} mm
  MaxRotAngle = {lim.max_rot_deg:.1f} deg
  (KUKA's defaults, +-5 mm and 5 deg, are far too small for a camera-guided approach.)

POSCORRMON object (stops the robot with an error when exceeded: keep it above POSCORR)
  MaxTrans    = {mon_trans_mm} mm   (POSCORR can reach {reach_mm:.1f} mm)
  MaxRotAngle = {mon_rot_deg} deg

KRL
  fvs_rsi.src: RSI_CREATE -> RSI_ON(#RELATIVE, {ipo_mode}) -> RSI_MOVECORR() -> RSI_OFF
  -> RSI_DELETE ({ipo_mode} matches [control] cycle_s). Put the approach start pose (camera
  sees the hole) before RSI_CREATE. Test at reduced override (T1) first.
"""
