"""Coverage-guided fuzzing of the robot-packet parser with atheris (libFuzzer), outside CI.

    pip install atheris
    python fuzz/fuzz_rob.py -runs=1000000 fuzz/corpus       # 10^6 inputs
    python fuzz/fuzz_rob.py -max_total_time=600 fuzz/corpus # or ten minutes

A corpus folder that does not exist yet is created and seeded with real packets (compact and
indented KR C4 <Rob>, the IPOC-only first packet, a <Sen>). libFuzzer prints its progress
(``#N ... exec/s``) and, on a finding, writes the input to ``crash-<sha1>`` and stops.

What counts as a finding: parse_rob raising anything but ProtocolError (with the service's
[rsi] max_datagram), or accepting a packet whose IPOC is empty or longer than 32 characters,
or whose typed values are not finite numbers. The Python code (fvs_rsi.protocol) is
instrumented for coverage; lxml's C code is not (it would need a libFuzzer build of libxml2).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import atheris

with atheris.instrument_imports():
    from fvs_rsi.config import RsiConfig
    from fvs_rsi.protocol.errors import ProtocolError
    from fvs_rsi.protocol.messages import CartesianPose
    from fvs_rsi.protocol.rob import parse_rob
    from fvs_rsi.protocol.xml_read import MAX_IPOC_CHARS

MAX_DATAGRAM = RsiConfig().max_datagram

SEEDS = {
    "compact.xml": (
        b'<Rob Type="KUKA"><RIst X="5.32000" Y="6.4" Z="111.30000" A="12.20000" B="0.00000"'
        b' C="12.50000"/><AIPos A1="8.2" A2="3.3" A3="111.67" A4="12.22220" A5="-35.20000"'
        b' A6="-12.50000"/><Delay D="11"/><IPOC>357</IPOC></Rob>'
    ),
    "krc4_indented.xml": (
        b'<Rob Type="KUKA">\n<RIst X="1350.000" Y="0.000" Z="1569.000" A="-180.000" B="0.000"'
        b' C="180.000"/>\n<RSol X="1350.000" Y="0.000" Z="1569.000" A="180.000" B="0.000"'
        b' C="180.000"/>\n<MACur A1="-1.924" A2="0.734" A3="2.369" A4="0.032" A5="0.239"'
        b' A6="-0.066"/>\n<Delay D="10"/>\n<DOUTS>0</DOUTS>\n<IPOC>6222796</IPOC>\n</Rob>\n'
    ),
    "ipoc_only.xml": b"<IPOC>123456789012</IPOC>",
    "sen.xml": (
        b'<Sen Type="ImFree"><EStr>message</EStr><RKorr X="0.0000" Y="0.0000" Z="0.0000"'
        b' A="0.0000" B="0.0000" C="0.0000"/><IPOC>6222796</IPOC></Sen>'
    ),
}


def test_one_input(data: bytes) -> None:
    try:
        frame = parse_rob(data, MAX_DATAGRAM)
    except ProtocolError:
        return
    if not 0 < len(frame.ipoc) <= MAX_IPOC_CHARS:
        raise AssertionError(f"accepted IPOC {frame.ipoc!r}")
    values: list[float] = []
    for field in (frame.rist, frame.rsol):
        if field is not None:
            assert isinstance(field, CartesianPose)
            values += field.as_tuple()
    for axes in (frame.aipos, frame.asipos, frame.eipos, frame.espos):
        if axes is not None:
            values += axes
    if not all(math.isfinite(v) for v in values):
        raise AssertionError(f"accepted a non-finite value in {data[:200]!r}")


def seed_corpus(argv: list[str]) -> None:
    """Create and seed each corpus folder named on the command line that does not exist."""
    for arg in argv[1:]:
        if arg.startswith("-"):
            continue
        folder = Path(arg)
        if not folder.exists():
            folder.mkdir(parents=True)
            for name, data in SEEDS.items():
                (folder / name).write_bytes(data)


if __name__ == "__main__":
    seed_corpus(sys.argv)
    atheris.Setup(sys.argv, test_one_input)
    atheris.Fuzz()
