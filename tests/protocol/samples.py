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

# Hostile payloads: each with the max_datagram it is sent under and the reason it is refused.
BILLION_LAUGHS = (
    b'<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol">'
    + b"".join(
        b'<!ENTITY lol%d "%s">' % (i, (b"&lol%d;" % (i - 1) if i > 1 else b"&lol;") * 10)
        for i in range(1, 10)
    )
    + b"]><Rob><IPOC>77</IPOC><DiL>&lol9;</DiL></Rob>"
)
XXE_FILE = (
    b'<!DOCTYPE Rob [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
    b"<Rob><DiL>&x;</DiL><IPOC>77</IPOC></Rob>"
)
XXE_NETWORK = (
    b'<!DOCTYPE Rob [<!ENTITY x SYSTEM "http://127.0.0.1:9/x">]>'
    b"<Rob><DiL>&x;</DiL><IPOC>77</IPOC></Rob>"
)
XXE_PARAMETER = (
    b'<!DOCTYPE Rob [<!ENTITY % p SYSTEM "http://127.0.0.1:9/p.dtd"> %p;]>'
    b"<Rob><IPOC>77</IPOC></Rob>"
)
EXTERNAL_DTD = b'<!DOCTYPE Rob SYSTEM "http://127.0.0.1:9/rob.dtd"><Rob><IPOC>77</IPOC></Rob>'
UTF16_DTD = (
    '<?xml version="1.0" encoding="UTF-16"?><!DOCTYPE Rob [<!ENTITY x "y">]>'
    "<Rob><DiL>&x;</DiL><IPOC>77</IPOC></Rob>"
).encode("utf-16")
DEEP_NESTING = b"<Rob>" + b"<a>" * 2700
JUNK_64K = bytes(range(256)) * 256
TRUNCATED = COMPACT[:150]

HOSTILE = {
    "billion laughs": (BILLION_LAUGHS, 8192, "DTD refused"),
    "XXE file": (XXE_FILE, 8192, "DTD refused"),
    "XXE network": (XXE_NETWORK, 8192, "DTD refused"),
    "XXE parameter entity": (XXE_PARAMETER, 8192, "DTD refused"),
    "external DTD": (EXTERNAL_DTD, 8192, "DTD refused"),
    "UTF-16 hiding a DTD": (UTF16_DTD, 8192, "malformed XML"),
    "deep nesting": (DEEP_NESTING, 8192, "malformed XML"),
    "deep nesting, big bound": (b"<Rob>" + b"<a>" * 20000, 65507, "malformed XML"),
    "64 KiB junk": (JUNK_64K, 8192, "datagram too large"),
    "64 KiB junk, big bound": (JUNK_64K[:65507], 65507, "malformed XML"),
    "truncated": (TRUNCATED, 8192, "malformed XML"),
    "NaN pose": (COMPACT.replace(b'X="5.32000"', b'X="NaN"'), 8192, "non-finite value"),
    "inf axis": (COMPACT.replace(b'A1="8.2"', b'A1="inf"'), 8192, "non-finite value"),
    "IPOC-less": (COMPACT.replace(b"<IPOC>357</IPOC>", b""), 8192, "missing IPOC"),
    "wrong root": (COMPACT.replace(b"Rob", b"Sen"), 8192, "root is not Rob"),
}
