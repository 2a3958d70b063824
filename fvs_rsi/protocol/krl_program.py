"""The KRL program that runs fvs-rsi's correction loop on the robot (fvs_rsi.src).

It sets the frames first ($TOOL = TOOL_DATA[n], $BASE = BASE_DATA[m]: RIst, POSCORR's
RefCorrSys and [camera.mount] all mean these), moves to the start pose, loads the signal flow
(RSI_CREATE: "fvs_rsi" loads fvs_rsi.rsix on RSI 4/5, RSI 3 needs "fvs_rsi.rsi" with the
extension), waits for the sensor PC (RSI_ON with nobody answering ends in KSS29002 RSITimeout),
starts RSI with each RKorr an increment (#RELATIVE), hands the motion to the sensor with
RSI_MOVECORR() until the STOP object fires (the service sends <Stop>1</Stop>) or RSI stops on
an error, then RSI_OFF / RSI_DELETE clean up.
"""

from __future__ import annotations

from fvs_rsi.protocol.rsi_context import CONTEXT_NAME

# RSI's interpolation modes by sensor cycle in seconds: #IPO_FAST = 4 ms, #IPO = 12 ms.
IPO_MODES = {0.004: "#IPO_FAST", 0.012: "#IPO"}
RSI_VERSIONS = (3, 4, 5)

_CHECK = """IF (ret <> RSIOK) THEN
  HALT
ENDIF"""


def ipo_mode(cycle_s: float) -> str:
    """The RSI_ON mode for the service's cycle; ValueError for a cycle RSI does not run."""
    for period_s, mode in IPO_MODES.items():
        if abs(cycle_s - period_s) < 1e-9:
            return mode
    raise ValueError(f"RSI runs at 0.004 s (#IPO_FAST) or 0.012 s (#IPO), not {cycle_s} s")


def rsi_create_name(rsi_version: int, context: str = CONTEXT_NAME) -> str:
    """What RSI_CREATE is given: RSI 4/5 append .rsix themselves, RSI 3 needs ".rsi"."""
    if rsi_version not in RSI_VERSIONS:
        raise ValueError(f"RSI version {rsi_version} is not one of 3, 4, 5")
    return f"{context}.rsi" if rsi_version == 3 else context


def _sensor_wait(sensor_ready_input: int) -> str:
    if sensor_ready_input:
        n = sensor_ready_input
        return f"""; Wait for the sensor PC: $IN[{n}] is its "serving" signal. RSI_ON with nobody
; answering ends in KSS29002 RSITimeout after the ETHERNET object's Timeout.
WAIT FOR $IN[{n}]"""
    return """; Wait for the sensor PC: start `fvs-rsi serve` there and check that it logs "serving"
; (RSI_ON with nobody answering ends in KSS29002 RSITimeout), then press Start to go on.
HALT"""


def render_krl_program(
    mode: str = "#IPO_FAST",
    rsi_version: int = 5,
    tool_number: int = 1,
    base_number: int = 1,
    sensor_ready_input: int = 0,
) -> str:
    if mode not in IPO_MODES.values():
        raise ValueError(f"unknown RSI interpolation mode {mode!r}")
    create = rsi_create_name(rsi_version)
    return f"""&ACCESS RVP
&REL 1
DEF fvs_rsi( )
; fvs-rsi: the camera-guided approach to a hole, corrected over RSI {rsi_version}.x (Ethernet).
; Written by `fvs-rsi rsi-config`; see fvs_rsi_robot_notes.txt for the signal flow settings.
;
; T1 checks before the first run (reduced speed, enabling switch in hand):
;  1. The pendant shows tool {tool_number} and base {base_number} active after the two lines
;     below: [camera.mount] was measured on this tool, RefCorrSys = Base means this base.
;  2. The sensor PC's log shows "serving" and, once RSI_ON ran, packets every cycle.
;  3. The first correction moves the camera TOWARD the hole. If it moves away, stop: the
;     mount, [rsi] correction_frame / RefCorrSys or the base is wrong.
;  4. Releasing the enabling switch stops the robot; the service then answers zeros.
DECL INT ret
DECL INT CONTID

;FOLD INI
  ;FOLD BASISTECH INI
    GLOBAL INTERRUPT DECL 3 WHEN $STOPMESS==TRUE DO IR_STOPM ( )
    INTERRUPT ON 3
    BAS (#INITMOV,0 )
  ;ENDFOLD (BASISTECH INI)
;ENDFOLD (INI)

; The frames RSI works in ([rsi] tool_number, base_number): RIst is this tool's TCP in this base.
$TOOL = TOOL_DATA[{tool_number}]
$BASE = BASE_DATA[{base_number}]
$IPO_MODE = #BASE  ; the robot carries camera and tool (an external TCP would need #TCP)

; Move to the approach start pose here (the camera must see the hole), e.g. PTP XSTART.
PTP $POS_ACT

; Load the signal flow (ETHERNET -> POSCORR, ETHERNET -> STOP); TRUE: runs in the controller.
ret = RSI_CREATE("{create}", CONTID, TRUE)
{_CHECK}

{_sensor_wait(sensor_ready_input)}

; Each RKorr is an increment (#RELATIVE); one packet per {mode} cycle.
ret = RSI_ON(#RELATIVE, {mode})
{_CHECK}

; The sensor moves the robot until it sends <Stop>1</Stop> (STOP object, ExitMoveCorr).
RSI_MOVECORR()

ret = RSI_OFF()
{_CHECK}

ret = RSI_DELETE(CONTID)
{_CHECK}
END
"""
