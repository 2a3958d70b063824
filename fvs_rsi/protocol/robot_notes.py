"""The text for the robot programmer: the files, the network, and what to check by hand.

The service mirrors the robot's POSCORR limits (config [rsi.poscorr]) to stop cleanly before the
robot would clamp or fault, and writes RKorr in the frame [rsi] correction_frame names; both only
work when the robot side is set the same way. rsi-config writes the context for that, but what a
given controller accepts cannot be tested here: the notes say where the files are inferred and
how to build the same flow by hand in RSIVisual.
"""

from __future__ import annotations

from fvs_rsi.config import RsiConfig
from fvs_rsi.protocol.ethernet_config import EthernetConfig
from fvs_rsi.protocol.krl_program import rsi_create_name
from fvs_rsi.protocol.rsi_context import (
    ETHERNET_PRECISION,
    STOP_CHANNEL,
    monitor_limits,
    poscorr_values,
)


def render_robot_notes(
    rsi: RsiConfig,
    ethernet: EthernetConfig,
    ipo_mode: str,
    rsi_version: int = 5,
    context_files: tuple[str, ...] = ("fvs_rsi.rsix",),
    ethernet_file: str = "RSI_EthernetConfig.xml",
) -> str:
    lim = poscorr_values(rsi)
    mon = monitor_limits(rsi.poscorr)
    extra = "".join(
        f"\n  out{e.indx} ({e.tag}) -> your own use (fixed value from [rsi] extra_answer)"
        for e in ethernet.receive
        if e.indx.isdigit() and int(e.indx) > STOP_CHANNEL
    )
    context_list = "\n".join(
        f"  {name:<22} -> C:\\KRC\\ROBOTER\\Config\\User\\Common\\SensorInterface\\"
        for name in context_files
    )
    inferred = (
        "the RSI 3 files follow ros-industrial/kuka_experimental's ros_rsi.rsi*; no public RSI 3\n"
        "  file holds POSCORR, POSCORRMON or STOP, so their ParamIDs and enum values are inferred"
        if rsi_version == 3
        else "the .rsix follows the RSIVisual 5.0 file kroshu/kuka_drivers ships; its diagram\n"
        "  part (Constructs) has no wire routing points, which RSIVisual redraws"
    )
    timeout, precision = rsi.ethernet_timeout_packets, ETHERNET_PRECISION
    if rsi.sensor_ready_input:
        wait = f"WAIT FOR $IN[{rsi.sensor_ready_input}] ([rsi] sensor_ready_input)"
    else:
        wait = 'HALT (start `fvs-rsi serve`, see it log "serving", press Start)'
    return f"""fvs-rsi: settings for the robot side (KUKA RSI {rsi_version}.x)
===========================================================

Files
  {ethernet_file:<22} -> C:\\KRC\\ROBOTER\\Config\\User\\Common\\SensorInterface\\
{context_list}
  fvs_rsi.src            -> KRC:\\R1\\Program\\
  RSI 4.x and 5.x (KSS 8.5+) load fvs_rsi.rsix: RSI_CREATE("fvs_rsi") appends the extension.
  RSI 3.x (KSS 8.2/8.3) loads fvs_rsi.rsi (+ .rsi.xml, .rsi.diagram): RSI_CREATE("fvs_rsi.rsi").
  A mismatch ends in "RSI_CREATE: file not found fvs_rsi.rsi.rsix". This program calls
  RSI_CREATE("{rsi_create_name(rsi_version)}"): written for RSI {rsi_version} (--rsi-version).
  iiQKA.OS2 (RSI 6): not supported (a different API: RSI_LOAD, RSI_ACTIVATE, RSI_PROCESS_ON).

Network (must match the service's [rsi] config)
  sensor PC IP_NUMBER = {ethernet.ip_number}, PORT = {ethernet.port}, SENTYPE = {ethernet.sentype}
  The robot sends to that address; the service answers each packet within the cycle.
  - Give RSI its own interface: on a KR C4 / C5 the KLI (or a second network card) set up for
    RSI in WorkVisual (Bus structure / Configuration -> network: "real-time UDP" / mixed IP),
    in its own subnet, connected straight to the sensor PC's RSI port (no office network, no
    switch shared with other traffic).
  - The controller's network set-up takes effect after a cold start (KSS: Shutdown -> Cold
    start, "Reload files"); a warm start keeps the old one.
  - On the sensor PC: [rsi] host = its address on that link, allowed_robots = [the robot's
    address]; check with `fvs-rsi doctor`.

Signal flow (the context file; check it in RSIVisual before the first run)
  ETHERNET1   ConfigFile = {ethernet_file}, Timeout = {timeout}
              (late answers before "KSS29002 ... RSITimeout"), Flag = -1, Precision = {precision}
  POSCORR1    CorrX..CorrC <- ETHERNET1 out1..out6 (RKorr.X .. RKorr.C)
              RefCorrSys = {lim["RefCorrSys"]} ([rsi] correction_frame = "{rsi.correction_frame}")
              LowerLimX = {lim["LowerLimX"]} mm   UpperLimX = {lim["UpperLimX"]} mm
              LowerLimY = {lim["LowerLimY"]} mm   UpperLimY = {lim["UpperLimY"]} mm
              LowerLimZ = {lim["LowerLimZ"]} mm   UpperLimZ = {lim["UpperLimZ"]} mm
              MaxRotAngle = {lim["MaxRotAngle"]} deg   (limits on the ACCUMULATED correction;
              KUKA's defaults, +-5 mm and 5 deg, are far too small for a camera approach)
  POSCORRMON1 MaxTrans = {mon.max_trans_mm} mm (POSCORR can reach {mon.reach_mm:.1f} mm),
              MaxRotAngle = {mon.max_rot_deg} deg (stops the robot with an error when exceeded:
              kept above POSCORR)
  STOP1       In1 <- ETHERNET1 out{STOP_CHANNEL} (Stop), Mode = ExitMoveCorr: ends
              RSI_MOVECORR() cleanly{extra}
  HOLDON is 0 on RKorr and Stop: with #RELATIVE, HOLDON=1 would repeat the last increment in
  every missed cycle.

  Uncertain: {inferred}. If RSI_CREATE or RSIVisual refuses the file, build the same flow by hand:
   1. WorkVisual -> open the project -> Editors -> RSI Visual (RSI 3: the RSIVisual tool) ->
      new signal flow named "fvs_rsi".
   2. Drag in ETHERNET (Communication), POSCORR and POSCORRMON (Sensor Correction) and STOP.
   3. ETHERNET: ConfigFile = {ethernet_file}, Timeout = {timeout}, Precision = {precision};
      give it {STOP_CHANNEL} outputs.
   4. Wire ETHERNET Out1..Out6 to POSCORR CorrX..CorrC and Out{STOP_CHANNEL} to STOP In1.
   5. Set POSCORR, POSCORRMON and STOP as listed above; save; copy the files as under Files.
   6. Run `fvs-rsi rsi-config --check DIR` on the saved files: it checks the pair.

KRL (fvs_rsi.src)
  $TOOL = TOOL_DATA[{rsi.tool_number}], $BASE = BASE_DATA[{rsi.base_number}]
  ([rsi] tool_number, base_number)
  -> start pose -> RSI_CREATE -> {wait}
  -> RSI_ON(#RELATIVE, {ipo_mode}) -> RSI_MOVECORR() -> RSI_OFF -> RSI_DELETE
  ({ipo_mode} matches [control] cycle_s). Put the approach start pose (camera sees the hole)
  before RSI_CREATE. Run it in T1 first: the checks are in the program's header.
"""
