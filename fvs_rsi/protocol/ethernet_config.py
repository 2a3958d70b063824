"""RSI_EthernetConfig.xml: the robot side's list of what it sends and what it reads.

The ETHERNET object of the RSI signal flow reads this file. CONFIG names the sensor PC
(IP_NUMBER, PORT: the robot is the UDP client), SENTYPE (must equal the Type= of every answer,
or the controller discards them all) and ONLYSEND (FALSE: the robot expects answers). SEND lists
the robot's elements (``DEF_RIst`` -> ``<RIst X.. C../>``, ``DEF_Delay`` -> ``<Delay D../>``,
a user tag ``DiL`` -> ``<DiL>..</DiL>``, ``Digout.o1`` -> attribute o1 of ``<Digout/>``); RECEIVE
the answer's elements it reads, each with an RSI object channel (INDX) and HOLDON: 0 = value
reset when an answer is late, 1 = last value repeated. With #RELATIVE corrections HOLDON=1 would
re-apply the last RKorr increment in every missed cycle, so RKorr and Stop use 0.

This module writes the file the service needs and reads a user's own file back, refusing a
malformed one with a message that names the file, the line and the problem.
"""

from __future__ import annotations

import ipaddress
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass

from lxml import etree

from fvs_rsi.errors import FvsRsiError
from fvs_rsi.files import FileRefused, read_bounded
from fvs_rsi.protocol.xml_write import escape

ELEMENT_TYPES = ("BOOL", "STRING", "LONG", "DOUBLE")
MAX_CHANNEL = 64  # ETHERNET has 64 in and 64 out channels
MAX_FILE_BYTES = 1 << 20
_TAG = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)?\Z")

# A file parser separate from the datagram one: comments allowed (KUKA's files carry them) and
# dropped, the encoding taken from the declaration, and still no DTD, entity or network access.
_FILE_PARSER = etree.XMLParser(
    resolve_entities=False,
    no_network=True,
    load_dtd=False,
    dtd_validation=False,
    huge_tree=False,
    remove_comments=True,
    remove_pis=True,
)


class EthernetConfigError(FvsRsiError, ValueError):
    """A malformed RSI_EthernetConfig.xml; the message names the file and the problem."""


def parse_xml_file(data: bytes, where: str) -> etree._Element:
    """A robot-side XML file's root (no DTD, no entities); EthernetConfigError if malformed."""
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        raise EthernetConfigError(f"{where}: DTDs and entity declarations are refused")
    try:
        root = etree.fromstring(data, _FILE_PARSER)
    except (etree.LxmlError, ValueError) as exc:
        raise EthernetConfigError(f"{where}: not well-formed XML: {exc}") from None
    if root.getroottree().docinfo.doctype:  # a DOCTYPE the byte scan missed (UTF-16 file)
        raise EthernetConfigError(f"{where}: DTDs and entity declarations are refused")
    return root


@dataclass(frozen=True, slots=True)
class ConfigElement:
    """One <ELEMENT TAG=.. TYPE=.. INDX=.. [HOLDON=..]/> of SEND or RECEIVE."""

    tag: str  # as written: "DEF_RIst", "RKorr.X", "DiL", "Digout.o1"
    type: str  # BOOL | STRING | LONG | DOUBLE
    indx: str  # "INTERNAL" for DEF_ values, else the channel "1".."64"
    holdon: int | None = None  # RECEIVE only: 0 reset when late, 1 repeat the last value

    @property
    def wire_element(self) -> str:
        """The element's name in the datagram: "DEF_RIst" -> "RIst", "RKorr.X" -> "RKorr"."""
        return self.tag.removeprefix("DEF_").split(".", 1)[0]

    @property
    def wire_attribute(self) -> str | None:
        """The attribute a dotted tag writes ("RKorr.X" -> "X"); None for a whole element."""
        _, dot, attribute = self.tag.partition(".")
        return attribute if dot else None


@dataclass(frozen=True, slots=True)
class EthernetConfig:
    ip_number: str  # the sensor PC, where the robot sends its packets
    port: int
    sentype: str
    onlysend: bool
    send: tuple[ConfigElement, ...]
    receive: tuple[ConfigElement, ...]

    @property
    def sent_elements(self) -> tuple[str, ...]:
        """Element names the robot's packets carry (besides IPOC), in file order."""
        return _unique(e.wire_element for e in self.send)

    @property
    def read_elements(self) -> tuple[str, ...]:
        """Element names the robot reads from an answer (besides IPOC), in file order."""
        return _unique(e.wire_element for e in self.receive)

    @property
    def holdon(self) -> Mapping[str, int | None]:
        """RECEIVE tag -> HOLDON (None where the file leaves it out)."""
        return {e.tag: e.holdon for e in self.receive}


def _unique(names: object) -> tuple[str, ...]:
    return tuple(dict.fromkeys(names))  # type: ignore[call-overload]


def service_config(
    sensor_ip: str, port: int, sentype: str, extra_answer: Mapping[str, str] | None = None
) -> EthernetConfig:
    """The file fvs-rsi needs: poses, axes and Delay sent; EStr, RKorr X..C and Stop read.

    RKorr.X..C take channels 1..6 (wire them to POSCORR CorrX..CorrC), Stop channel 7 (to the
    STOP object), HOLDON 0 on all three (see the module header). Fixed extra answer elements
    ([rsi] extra_answer) follow on channels 8.. with HOLDON 1: they are constants, so repeating
    the last value on a late answer is exactly their meaning; TYPE is read off the value.
    """
    send = tuple(
        ConfigElement(tag, "LONG" if tag == "DEF_Delay" else "DOUBLE", "INTERNAL")
        for tag in ("DEF_RIst", "DEF_RSol", "DEF_AIPos", "DEF_ASPos", "DEF_Delay")
    )
    receive = [ConfigElement("DEF_EStr", "STRING", "INTERNAL")]
    receive += [
        ConfigElement(f"RKorr.{axis}", "DOUBLE", str(channel), holdon=0)
        for channel, axis in enumerate("XYZABC", start=1)
    ]
    receive.append(ConfigElement("Stop", "BOOL", "7", holdon=0))
    for channel, (tag, text) in enumerate((extra_answer or {}).items(), start=8):
        receive.append(ConfigElement(tag, _value_type(text), str(channel), holdon=1))
    config = EthernetConfig(sensor_ip, port, sentype, False, send, tuple(receive))
    _check(config, "(generated)")
    return config


def _value_type(text: str) -> str:
    try:
        int(text)
        return "LONG"
    except ValueError:
        pass
    try:
        float(text)
        return "DOUBLE"
    except ValueError:
        return "STRING"


def render_ethernet_config(config: EthernetConfig) -> str:
    """The file's text, laid out like KUKA's examples."""

    def elements(items: tuple[ConfigElement, ...]) -> str:
        lines = []
        for e in items:
            holdon = "" if e.holdon is None else f' HOLDON="{e.holdon}"'
            attrs = f'TAG="{escape(e.tag)}" TYPE="{e.type}" INDX="{escape(e.indx)}"{holdon}'
            lines.append(f"         <ELEMENT {attrs} />")
        return "\n".join(lines)

    return f"""<ROOT>
   <!-- Written by fvs-rsi rsi-config. The ETHERNET object of the signal flow reads it. -->
   <CONFIG>
      <IP_NUMBER>{escape(config.ip_number)}</IP_NUMBER>
      <PORT>{config.port}</PORT>
      <SENTYPE>{escape(config.sentype)}</SENTYPE>
      <ONLYSEND>{"TRUE" if config.onlysend else "FALSE"}</ONLYSEND>
   </CONFIG>
   <SEND>
      <ELEMENTS>
{elements(config.send)}
      </ELEMENTS>
   </SEND>
   <RECEIVE>
      <ELEMENTS>
{elements(config.receive)}
      </ELEMENTS>
   </RECEIVE>
</ROOT>
"""


def read_ethernet_config(path: str | os.PathLike[str]) -> EthernetConfig:
    """Read a user's RSI_EthernetConfig.xml; EthernetConfigError names the file and problem."""
    where = str(path)
    try:
        data = read_bounded(path, MAX_FILE_BYTES)  # regular files only, size checked first
    except FileRefused as exc:
        raise EthernetConfigError(str(exc)) from None
    return parse_ethernet_config(data, where)


def parse_ethernet_config(data: bytes, where: str = "RSI_EthernetConfig.xml") -> EthernetConfig:
    if len(data) > MAX_FILE_BYTES:
        raise EthernetConfigError(f"{where}: larger than {MAX_FILE_BYTES} bytes")
    root = parse_xml_file(data, where)
    if root.tag != "ROOT":
        raise EthernetConfigError(f"{where}: root element is <{root.tag}>, expected <ROOT>")
    cfg = _one(root, "CONFIG", where)
    port_text = _text(cfg, "PORT", where)
    if not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
        raise EthernetConfigError(f"{where}: CONFIG/PORT {port_text!r} is not a port number")
    onlysend_el = cfg.find("ONLYSEND")
    onlysend = (onlysend_el.text or "").strip().upper() if onlysend_el is not None else "FALSE"
    if onlysend not in ("TRUE", "FALSE"):
        raise EthernetConfigError(f"{where}: CONFIG/ONLYSEND must be TRUE or FALSE")
    config = EthernetConfig(
        ip_number=_text(cfg, "IP_NUMBER", where),
        port=int(port_text),
        sentype=_text(cfg, "SENTYPE", where),
        onlysend=onlysend == "TRUE",
        send=_elements(root, "SEND", where, onlysend == "TRUE"),
        receive=_elements(root, "RECEIVE", where, onlysend == "TRUE"),
    )
    _check(config, where)
    return config


def _one(parent: etree._Element, tag: str, where: str) -> etree._Element:
    found = parent.findall(tag)
    if len(found) != 1:
        problem = "missing" if not found else f"appears {len(found)} times"
        raise EthernetConfigError(f"{where}: <{tag}> {problem} under <{parent.tag}>")
    return found[0]


def _text(parent: etree._Element, tag: str, where: str) -> str:
    text = (_one(parent, tag, where).text or "").strip()
    if not text:
        raise EthernetConfigError(f"{where}: {parent.tag}/{tag} is empty")
    return text


def _elements(
    root: etree._Element, section: str, where: str, optional: bool
) -> tuple[ConfigElement, ...]:
    blocks = root.findall(section)
    if not blocks and optional:  # ONLYSEND TRUE: no RECEIVE needed
        return ()
    block = _one(root, section, where)
    items = block.findall("ELEMENTS/ELEMENT")
    if len(block.findall("ELEMENTS")) != 1:
        raise EthernetConfigError(f"{where}: <{section}> needs one <ELEMENTS> list")
    result = []
    for item in items:
        line = f"{where}:{item.sourceline}"
        missing = [name for name in ("TAG", "TYPE", "INDX") if not item.get(name)]
        if missing:
            raise EthernetConfigError(f"{line}: {section} ELEMENT lacks {', '.join(missing)}")
        holdon_text = item.get("HOLDON")
        if holdon_text is not None and holdon_text.strip() not in ("0", "1"):
            raise EthernetConfigError(f"{line}: HOLDON must be 0 or 1, not {holdon_text!r}")
        result.append(
            ConfigElement(
                tag=item.get("TAG", "").strip(),
                type=item.get("TYPE", "").strip().upper(),
                indx=item.get("INDX", "").strip().upper(),
                holdon=None if holdon_text is None else int(holdon_text),
            )
        )
    return tuple(result)


def _check(config: EthernetConfig, where: str) -> None:
    """The rules every config obeys, whether generated or read."""
    try:
        ipaddress.ip_address(config.ip_number)
    except ValueError:
        raise EthernetConfigError(
            f"{where}: IP_NUMBER {config.ip_number!r} is not an IP address"
        ) from None
    if not 1 <= config.port <= 65535:
        raise EthernetConfigError(f"{where}: PORT {config.port} is not a fixed port number")
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.\-]*", config.sentype):
        raise EthernetConfigError(f"{where}: SENTYPE {config.sentype!r} is not a plain name")
    for section, items in (("SEND", config.send), ("RECEIVE", config.receive)):
        seen: set[str] = set()
        for e in items:
            if not _TAG.match(e.tag):
                raise EthernetConfigError(f"{where}: {section} TAG {e.tag!r} is not a valid tag")
            if e.tag in seen:
                raise EthernetConfigError(f"{where}: {section} TAG {e.tag!r} appears twice")
            seen.add(e.tag)
            if e.type not in ELEMENT_TYPES:
                raise EthernetConfigError(
                    f"{where}: {section} {e.tag}: TYPE {e.type!r} is not one of "
                    + "/".join(ELEMENT_TYPES)
                )
            internal = e.indx == "INTERNAL"
            if internal != e.tag.startswith("DEF_") or (
                not internal and not (e.indx.isdigit() and 1 <= int(e.indx) <= MAX_CHANNEL)
            ):
                raise EthernetConfigError(
                    f"{where}: {section} {e.tag}: INDX {e.indx!r} must be INTERNAL for DEF_ "
                    f"tags and a channel 1..{MAX_CHANNEL} otherwise"
                )
