"""RSI_EthernetConfig.xml: what fvs-rsi writes reads back; a user's file is read or refused."""

from __future__ import annotations

from pathlib import Path

import pytest

from fvs_rsi.protocol.ethernet_config import (
    ConfigElement,
    EthernetConfigError,
    parse_ethernet_config,
    read_ethernet_config,
    render_ethernet_config,
    service_config,
)
from fvs_rsi.protocol.krl_program import ipo_mode, render_krl_program

# KUKA's example from shared/reference/rsi.md, with a comment and CRLF as the controller has it.
KUKA_EXAMPLE = b"""<ROOT>\r
   <!-- example -->\r
   <CONFIG>\r
      <IP_NUMBER>10.100.48.101</IP_NUMBER>\r
      <PORT>49152</PORT>\r
      <SENTYPE>ImFree</SENTYPE>\r
      <ONLYSEND>FALSE</ONLYSEND>\r
   </CONFIG>\r
   <SEND><ELEMENTS>\r
         <ELEMENT TAG="DEF_RIst" TYPE="DOUBLE" INDX="INTERNAL" />\r
         <ELEMENT TAG="DEF_AIPos" TYPE="DOUBLE" INDX="INTERNAL" />\r
         <ELEMENT TAG="DEF_Delay" TYPE="LONG" INDX="INTERNAL" />\r
         <ELEMENT TAG="DiL" TYPE="LONG" INDX="1" />\r
         <ELEMENT TAG="Digout.o1" TYPE="BOOL" INDX="2" />\r
         <ELEMENT TAG="Digout.o2" TYPE="BOOL" INDX="3" />\r
   </ELEMENTS></SEND>\r
   <RECEIVE><ELEMENTS>\r
         <ELEMENT TAG="DEF_EStr" TYPE="STRING" INDX="INTERNAL" />\r
         <ELEMENT TAG="RKorr.X" TYPE="DOUBLE" INDX="1" HOLDON="0" />\r
         <ELEMENT TAG="Stop" TYPE="BOOL" INDX="7" HOLDON="1" />\r
   </ELEMENTS></RECEIVE>\r
</ROOT>\r
"""


def test_kuka_example_says_what_the_robot_sends_and_reads() -> None:
    config = parse_ethernet_config(KUKA_EXAMPLE)
    assert (config.ip_number, config.port, config.sentype, config.onlysend) == (
        "10.100.48.101", 49152, "ImFree", False,
    )  # fmt: skip
    assert config.sent_elements == ("RIst", "AIPos", "Delay", "DiL", "Digout")
    assert config.read_elements == ("EStr", "RKorr", "Stop")
    assert dict(config.holdon) == {"DEF_EStr": None, "RKorr.X": 0, "Stop": 1}
    assert config.send[4] == ConfigElement("Digout.o1", "BOOL", "2")
    assert config.send[4].wire_attribute == "o1" and config.send[3].wire_attribute is None


def test_what_the_service_writes_reads_back_unchanged(tmp_path: Path) -> None:
    config = service_config("192.168.1.20", 49153, "ImFree", {"DiO": "5", "Msg": "ok"})
    path = tmp_path / "RSI_EthernetConfig.xml"
    path.write_text(render_ethernet_config(config))
    back = read_ethernet_config(path)
    assert back == config
    assert back.sent_elements == ("RIst", "RSol", "AIPos", "ASPos", "Delay")
    assert back.read_elements == ("EStr", "RKorr", "Stop", "DiO", "Msg")
    rkorr = [e for e in back.receive if e.wire_element == "RKorr"]
    assert [(e.tag, e.indx, e.holdon) for e in rkorr] == [
        (f"RKorr.{axis}", str(i), 0) for i, axis in enumerate("XYZABC", start=1)
    ]
    assert back.holdon["Stop"] == 0
    assert [(e.type, e.indx, e.holdon) for e in back.receive[-2:]] == [
        ("LONG", "8", 1), ("STRING", "9", 1),
    ]  # fmt: skip


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ((b"ROOT>", b"ROOTS>"), "root element is <ROOTS>, expected <ROOT>"),
        ((b"</ROOT>", b""), "not well-formed XML"),
        ((b"<PORT>49152</PORT>", b""), "<PORT> missing under <CONFIG>"),
        ((b"<PORT>49152</PORT>", b"<PORT>99999</PORT>"), "CONFIG/PORT '99999'"),
        ((b"10.100.48.101", b"robot-pc"), "IP_NUMBER 'robot-pc' is not an IP address"),
        ((b"<SENTYPE>ImFree</SENTYPE>", b"<SENTYPE></SENTYPE>"), "CONFIG/SENTYPE is empty"),
        ((b"<ONLYSEND>FALSE", b"<ONLYSEND>MAYBE"), "ONLYSEND must be TRUE or FALSE"),
        ((b'TYPE="LONG" INDX="1"', b'TYPE="INT" INDX="1"'), "TYPE 'INT' is not one of"),
        ((b'TAG="DiL" TYPE="LONG" INDX="1"', b'TAG="DiL" TYPE="LONG" INDX="65"'), "INDX '65'"),
        ((b'INDX="1" HOLDON="0"', b'INDX="1" HOLDON="2"'), "HOLDON must be 0 or 1"),
        ((b'TAG="DiL" TYPE="LONG" INDX="1" ', b'TYPE="LONG" INDX="1" '), "ELEMENT lacks TAG"),
        ((b'TAG="Digout.o2"', b'TAG="Digout.o1"'), "TAG 'Digout.o1' appears twice"),
        ((b'TAG="DiL"', b'TAG="Di L"'), "is not a valid tag"),
        ((b"<ROOT>", b'<!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]><ROOT>'), "DTD"),
    ],
)
def test_malformed_user_files_are_refused_with_file_and_problem(
    tmp_path: Path, change: tuple[bytes, bytes], message: str
) -> None:
    path = tmp_path / "RSI_EthernetConfig.xml"
    path.write_bytes(KUKA_EXAMPLE.replace(*change))
    with pytest.raises(EthernetConfigError) as info:
        read_ethernet_config(path)
    assert str(info.value).startswith(str(path))
    assert message in str(info.value)


def test_problem_lines_are_named(tmp_path: Path) -> None:
    path = tmp_path / "cfg.xml"
    path.write_bytes(KUKA_EXAMPLE.replace(b'HOLDON="0"', b'HOLDON="x"'))
    with pytest.raises(EthernetConfigError, match=r"cfg\.xml:19: HOLDON"):
        read_ethernet_config(path)


def test_utf16_file_hiding_a_dtd_is_refused() -> None:
    text = KUKA_EXAMPLE.decode().replace("<ROOT>", '<!DOCTYPE ROOT [<!ENTITY x "y">]><ROOT>', 1)
    data = ('<?xml version="1.0" encoding="UTF-16"?>' + text).encode("utf-16")
    with pytest.raises(EthernetConfigError, match="DTD"):
        parse_ethernet_config(data)


def test_missing_file() -> None:
    with pytest.raises(EthernetConfigError, match=r"nothere\.xml: file not found"):
        read_ethernet_config("nothere.xml")


def test_krl_program_holds_the_rsi_calls_in_order() -> None:
    text = render_krl_program(ipo_mode(0.004))
    calls = [
        'RSI_CREATE("fvs_rsi", CONTID, TRUE)',
        "RSI_ON(#RELATIVE, #IPO_FAST)",
        "RSI_MOVECORR()",
        "RSI_OFF()",
        "RSI_DELETE(CONTID)",
    ]
    positions = [text.index(call) for call in calls]
    assert positions == sorted(positions)
    assert text.count("IF (ret <> RSIOK) THEN") == 4
    assert text.startswith("&ACCESS") and text.rstrip().endswith("END")
    assert "RSI_ON(#RELATIVE, #IPO)" in render_krl_program(ipo_mode(0.012))
    with pytest.raises(ValueError, match=r"0\.004 s"):
        ipo_mode(0.008)
