"""Real-format RSI packets shared by the protocol tests (from shared/reference/rsi.md)."""

COMPACT = (
    b'<Rob Type="KUKA"><RIst X="5.32000" Y="6.4" Z="111.30000" A="12.20000" B="0.00000"'
    b' C="12.50000"/><AIPos A1="8.2" A2="3.3" A3="111.67" A4="12.22220" A5="-35.20000"'
    b' A6="-12.50000"/><EIPos E1="1000.00000" E2="2000.00000" E3="3000.00000" E4="4000.00000"'
    b' E5="5000.00000" E6="6000.00000"/><Delay D="11"/><IPOC>357</IPOC></Rob>'
)

# A KR C4 packet as printed by a C# sensor program: indentation and user elements.
KRC4_INDENTED = b"""<Rob Type="KUKA">
<RIst X="1350.000" Y="0.000" Z="1569.000" A="-180.000" B="0.000" C="180.000"/>
<RSol X="1350.000" Y="0.000" Z="1569.000" A="180.000" B="0.000" C="180.000"/>
<MACur A1="-1.924" A2="0.734" A3="2.369" A4="0.032" A5="0.239" A6="-0.066"/>
<Delay D="10"/>
<POSMON X="0.000" Y="0.000" Z="0.000" A="0.000" B="0.000" C="0.000"/>
<DOUTS>0</DOUTS>
<DINS>0</DINS>
<IPOC>6222796</IPOC>
</Rob>
"""

SEN_SAMPLE = (
    b'<Sen Type="ImFree"><EStr>message</EStr><RKorr X="0.0000" Y="0.0000" Z="0.0000"'
    b' A="0.0000" B="0.0000" C="0.0000"/><IPOC>6222796</IPOC></Sen>'
)
