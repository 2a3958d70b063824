"""The KRL program that runs fvs-rsi's correction loop on the robot (fvs_rsi.src).

RSI_CREATE loads the signal flow (ETHERNET -> POSCORR, ETHERNET -> STOP; built in RSI Visual),
RSI_ON(#RELATIVE, ...) starts it with each RKorr an increment added to the accumulated
correction, RSI_MOVECORR() hands the motion to the sensor until the STOP object fires (the
service sends <Stop>1</Stop>) or RSI stops on an error, then RSI_OFF / RSI_DELETE clean up.
"""

from __future__ import annotations

SIGNAL_FLOW = "fvs_rsi"  # RSI Visual file name: fvs_rsi.rsix (RSI 5) / fvs_rsi.rsi (RSI 4)

# RSI's interpolation modes by sensor cycle in seconds: #IPO_FAST = 4 ms, #IPO = 12 ms.
IPO_MODES = {0.004: "#IPO_FAST", 0.012: "#IPO"}

_CHECK = """IF (ret <> RSIOK) THEN
  HALT
ENDIF"""


def ipo_mode(cycle_s: float) -> str:
    """The RSI_ON mode for the service's cycle; ValueError for a cycle RSI does not run."""
    for period_s, mode in IPO_MODES.items():
        if abs(cycle_s - period_s) < 1e-9:
            return mode
    raise ValueError(f"RSI runs at 0.004 s (#IPO_FAST) or 0.012 s (#IPO), not {cycle_s} s")


def render_krl_program(mode: str = "#IPO_FAST", signal_flow: str = SIGNAL_FLOW) -> str:
    if mode not in IPO_MODES.values():
        raise ValueError(f"unknown RSI interpolation mode {mode!r}")
    return f"""&ACCESS RVP
&REL 1
DEF fvs_rsi( )
; fvs-rsi: the camera-guided approach to a hole, corrected over RSI (Ethernet).
; Written by `fvs-rsi rsi-config`; see fvs_rsi_robot_notes.txt for the signal flow settings.
DECL INT ret
DECL INT CONTID

;FOLD INI
  ;FOLD BASISTECH INI
    GLOBAL INTERRUPT DECL 3 WHEN $STOPMESS==TRUE DO IR_STOPM ( )
    INTERRUPT ON 3
    BAS (#INITMOV,0 )
  ;ENDFOLD (BASISTECH INI)
;ENDFOLD (INI)

; Move to the approach start pose here (the camera must see the hole), e.g. PTP XSTART.
PTP $POS_ACT

; Load the signal flow (ETHERNET -> POSCORR, ETHERNET -> STOP); TRUE: runs in the controller.
ret = RSI_CREATE("{signal_flow}", CONTID, TRUE)
{_CHECK}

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
