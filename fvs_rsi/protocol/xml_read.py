"""Reading RSI datagrams safely: one hardened, reused lxml parser and the value readers.

Why each guard exists:
- Size first (``max_datagram``): nothing larger than a real packet reaches the parser.
- ``<!DOCTYPE`` / ``<!ENTITY`` are refused by a byte scan before parsing, so billion-laughs and
  XXE payloads cost one ``in`` test. The parser is forced to UTF-8, so a UTF-16 or EBCDIC
  document cannot hide a DOCTYPE from that scan (it fails to parse instead), and it never
  loads a DTD, resolves an entity or touches the network in any case.
- Depth: libxml2 itself stops at 256 levels (huge_tree off); the readers then allow nothing
  below the children of the root (real packets are two levels deep).
- Values: float() reads "nan" and "inf" too: non-finite values are refused, so a pose value
  is a finite number or an error. (float() also reads PEP 515 underscores, "1_0" = 10; that
  reading is unambiguous, so it is left alone.)
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import TypeVar

from lxml import etree

from fvs_rsi.protocol.errors import ProtocolError

DEFAULT_MAX_DATAGRAM = 8192  # bytes, [rsi] max_datagram
MAX_IPOC_CHARS = 32  # an IPOC is a counter; 32 characters hold any 64-bit value with room

# One parser for every datagram. lxml parsers are reusable and keep their option set; building
# one per packet would cost more than parsing the packet.
_PARSER = etree.XMLParser(
    encoding="utf-8",
    resolve_entities=False,
    no_network=True,
    load_dtd=False,
    dtd_validation=False,
    attribute_defaults=False,
    huge_tree=False,
    collect_ids=False,
)

# The error path's cheap look for the IPOC: exact tag, digits only (a bad packet's IPOC is only
# worth echoing when it is unambiguous); zero is no cycle of the robot's counter.
_IPOC_SCAN = re.compile(rb"<IPOC>\s*(?=\d*[1-9])(\d{1,%d})\s*</IPOC>" % MAX_IPOC_CHARS)


def ipoc_candidates(data: bytes) -> tuple[str, ...]:
    """Every ``<IPOC>digits</IPOC>`` in the bytes, wherever it stands (comments, CDATA, nested
    elements included)."""
    return tuple(m.decode("ascii") for m in _IPOC_SCAN.findall(data))


def ambiguous_ipoc(data: bytes) -> bool:
    """More than one IPOC tag anywhere in the bytes, or CDATA (which could hide one, and which
    no RSI packet carries): then no single IPOC is the packet's."""
    return data.count(b"IPOC") > 2 or b"<![CDATA[" in data


def scan_ipoc(data: bytes) -> str | None:
    """The IPOC digits of a (possibly bad) datagram, or None when they cannot be read or are
    ambiguous."""
    if ambiguous_ipoc(data):
        return None
    match = _IPOC_SCAN.search(data)
    return match.group(1).decode("ascii") if match else None


def parse_root(data: bytes, max_datagram: int) -> etree._Element:
    """Parse one datagram into its root element, or raise ProtocolError (without IPOC)."""
    size = len(data)
    if size > max_datagram:
        raise ProtocolError("datagram too large", f"{size} bytes > {max_datagram}")
    if not size:
        raise ProtocolError("empty datagram")
    if b"<!" in data and (b"<!DOCTYPE" in data or b"<!ENTITY" in data):
        raise ProtocolError("DTD refused")
    try:
        return etree.fromstring(data, _PARSER)
    except (etree.LxmlError, ValueError) as exc:
        raise ProtocolError("malformed XML", str(exc)[:120]) from None


Message = TypeVar("Message")
_N = TypeVar("_N", int, float)


def read_datagram(
    data: bytes, max_datagram: int, reader: Callable[[etree._Element], Message]
) -> Message:
    """Parse ``data`` and hand its root to ``reader``; any ProtocolError on the way gets the
    packet's IPOC attached when the bytes still show one."""
    try:
        return reader(parse_root(data, max_datagram))
    except ProtocolError as err:
        if err.ipoc is None:
            err.ipoc = scan_ipoc(data)
        raise


def read_number(text: str | None, where: str) -> float:
    """A finite decimal number from attribute/element text."""
    value = _converted(text, where, float)
    # x - x is 0 for every finite x and NaN for ±inf and NaN: one test for both.
    if value - value != 0.0:
        raise ProtocolError("non-finite value", f"{where}={str(text)[:32]!r}")
    return value


def read_int(text: str | None, where: str) -> int:
    return _converted(text, where, int)


def _converted(text: str | None, where: str, convert: Callable[[str], _N]) -> _N:
    if text is None:
        raise ProtocolError("missing value", where)
    try:
        return convert(text)
    except ValueError:
        raise ProtocolError("non-numeric value", f"{where}={text[:32]!r}") from None


def read_numbers(element: etree._Element, names: list[str]) -> tuple[float, ...]:
    """The named attributes of ``element`` as finite numbers, in the order of ``names``.

    Fast path, taken by every real packet: the attributes are exactly ``names`` in that order;
    convert them all and test the sum once (finite values give a finite sum unless it
    overflows). Anything else reruns name by name, which names the bad or missing value or,
    for a reordered element or the overflow case, returns the values after all. Attributes
    beyond ``names`` are ignored.
    """
    if element.keys() == names:
        try:
            values = tuple(map(float, element.values()))
        except ValueError:
            pass
        else:
            total = sum(values)
            if total - total == 0.0:
                return values
    get = element.get
    tag = element.tag
    return tuple([read_number(get(name), f"{tag}.{name}") for name in names])


def read_ipoc(element: etree._Element) -> str:
    """The IPOC text, stripped; opaque but bounded and non-empty."""
    if len(element):
        raise ProtocolError("nesting too deep", "IPOC")
    text = (element.text or "").strip()
    if not text:
        raise ProtocolError("empty IPOC")
    if len(text) > MAX_IPOC_CHARS:
        raise ProtocolError("bad IPOC", f"{len(text)} characters")
    return text


def read_counter_ipoc(element: etree._Element) -> str:
    """The robot's IPOC: plain ASCII digits, not zero, at most MAX_IPOC_CHARS, XML whitespace
    around it allowed (no sign, point, exponent or underscore: "+5", "5.0", "-5" and "0" are
    not cycles of the robot's counter)."""
    text = read_ipoc(element)
    if not (text.isascii() and text.isdigit()) or not text.strip("0"):
        raise ProtocolError("bad IPOC", repr(text))
    return text


def type_attribute(root: etree._Element) -> str:
    """Type= as KUKA writes it, TYPE= as some simulators do; "" when neither is there."""
    value = root.get("Type")
    if value is None:
        value = root.get("TYPE", "")
    return value
