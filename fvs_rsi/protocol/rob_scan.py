"""The fast reading of a <Rob> datagram: the packets real controllers send, without lxml.

A KR C4 sends a flat ``<Rob>``: the typed elements of its SEND list, user elements (MACur,
POSMON, DOUTS, Digout ...), Delay, IPOC; simulators and sensor programs add an XML declaration,
``TYPE=``, CRLF and indentation, more decimals. ``scan_rob`` reads that shape, the compact
packet with one match and any other with one compiled regex per element, and gives what the
full parser (lxml and rob.py's element walk, the spec) gives for it. It accepts a strict subset
of what the full parser accepts, only where the reading is provably the same:

- printable ASCII only in names, values and text (the bytes are then their own UTF-8 decoding),
  no ``&`` (no entity or character reference to resolve), no ``<!`` (no comment, CDATA or DTD),
  no ``<?`` but a UTF-8 XML 1.0 declaration at the very start;
- names without a colon (no namespace prefix to resolve); user elements without nesting; no CR,
  tab or newline inside an attribute value (XML normalises them to spaces) and no CR in text
  (read as LF); no ``xml`` in a user element's attributes (``xmlns=`` would rename the tag);
- attributes written as KUKA writes them, one space before each and ``name="value"``; white
  space between elements and before a tag's ``>`` or ``/>`` as XML allows it;
- typed elements with exactly their attributes in order, each value a plain decimal of at most
  215 digits (so float() reads it as the full parser's float() does, finite); Delay D and the
  IPOC plain digits, the IPOC not zero;
- at most one of each element, exactly one IPOC.

Everything else gives None and the full parser decides: it reads the packet or refuses it with
its own error. So the scan never accepts a packet the full parser refuses, and never reads one
differently (tests/protocol/test_rob_scan.py holds the two together on generated packets of
every style and their mutations).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

from fvs_rsi.protocol.messages import EMPTY_MAPPING

POSE_NAMES = ["X", "Y", "Z", "A", "B", "C"]
AXIS_NAMES = ["A1", "A2", "A3", "A4", "A5", "A6"]
EXTERNAL_NAMES = ["E1", "E2", "E3", "E4", "E5", "E6"]
# The typed elements with their attributes, in RobotFrame's field order (the full parser's
# element walk, rob.py, takes its slots from this table too).
TYPED = (
    ("RIst", POSE_NAMES),
    ("RSol", POSE_NAMES),
    ("AIPos", AXIS_NAMES),
    ("ASPos", AXIS_NAMES),
    ("EIPos", EXTERNAL_NAMES),
    ("ESPos", EXTERNAL_NAMES),
)

_W = "[ \t\r\n]*"  # XML's white space; re's \s would also take \f and \v, which XML refuses
_NAME = r"[A-Za-z_][A-Za-z0-9_.\-]*"
# An attribute value as lxml returns it: printable ASCII without " & < > (no CR, LF or tab,
# which attribute normalisation would turn into spaces).
_CHARS = "[ !#-%'-;=?-~]*"
_TEXT = "[\t\n !-%'-;=?-~]*"  # element text: no CR (read as LF), no < & >
# A decimal float() reads alike from lxml's str and from these groups; at most 215 digits, so
# it is finite (< 1e215), and so is the sum the full parser's read_numbers tests.
_NUMBER = r'="(-?[0-9]{1,15}+\.?[0-9]{0,200}+)"'
_DELAY = '<Delay D="([0-9]{1,18})"'
_IPOC = "([0-9]{1,32})"


def _attributes(names: list[str]) -> str:
    return "".join(" " + name + _NUMBER for name in names)


# The compact packet a KR C4 sends, byte for byte: <Rob Type="..."> (a plain name), the typed
# elements in RobotFrame's order, each at most once, an optional Delay, the IPOC, </Rob>, and
# nothing else: one match, about 2.5 µs less than the element scan below (bench_protocol).
# Groups (the layout of every reading here, see Groups): 1 Type; 2-37 the six typed elements'
# values, six each, in RobotFrame's order; 38 Delay D; 39 IPOC.
_CANONICAL = re.compile(
    '<Rob Type="([A-Za-z0-9_]{0,32})">'
    + "".join("(?:<" + tag + _attributes(names) + "/>)?" for tag, names in TYPED)
    + "(?:"
    + _DELAY
    + "/>)?<IPOC>"
    + _IPOC
    + r"</IPOC></Rob>\Z"
)

# The declaration (XML 1.0, UTF-8 or no encoding declared, standalone or not) and <Rob ...>.
_HEAD = re.compile(
    "".join(
        [
            r"""(?:<\?xml[ \t\r\n]+version[ \t\r\n]*=[ \t\r\n]*(?:"1\.0"|'1\.0')""",
            r"""(?:[ \t\r\n]+encoding[ \t\r\n]*=[ \t\r\n]*(?:"[Uu][Tt][Ff]-8"|'[Uu][Tt][Ff]-8')""",
            ")?",
            r"""(?:[ \t\r\n]+standalone[ \t\r\n]*=[ \t\r\n]*(?:"(?:yes|no)"|'(?:yes|no)'))?""",
            _W + r"\?>)?",
            _W + '<Rob(?: (?:Type|TYPE)="(' + _CHARS + ')")?' + _W + ">",
        ]
    )
)

# One child of <Rob>, the white space before it included. Groups: 1 RIst|RSol, 2-7 its values;
# 8 AIPos|ASPos, 9-14; 15 EIPos|ESPos, 16-21; 22 Delay D; 23 IPOC; 24 a user element's name,
# 25 its attributes, 26 its text. Which one matched is the match's lastindex: 7, 14, 21, 22,
# 23, or 25/26 for a user element (25 when it has no text, 26 when it has).
_TOKEN = re.compile(
    "".join(
        [
            _W + "<(?:",
            "(RIst|RSol)" + _attributes(POSE_NAMES) + _W + "/>|",
            "(AIPos|ASPos)" + _attributes(AXIS_NAMES) + _W + "/>|",
            "(EIPos|ESPos)" + _attributes(EXTERNAL_NAMES) + _W + "/>|",
            _DELAY[1:] + _W + "/>|",
            "IPOC" + _W + ">" + _W + _IPOC + _W + "</IPOC" + _W + ">|",
            "(?P<name>" + _NAME + ")((?: " + _NAME + '="' + _CHARS + '")*)' + _W,
            "(?:/>|>(" + _TEXT + ")</(?P=name)" + _W + ">))",
        ]
    )
)
_ATTR = re.compile(" (" + _NAME + ')="(' + _CHARS + ')"')
_TAIL = re.compile(_W + "</Rob" + _W + ">" + _W + r"\Z")

# A typed element's tag -> index in Groups of its first value.
_FIRST = {tag: 1 + 6 * slot for slot, (tag, _) in enumerate(TYPED)}
_RESERVED = frozenset(_FIRST) | {"Delay", "IPOC"}

Extra = Mapping[str, Mapping[str, str] | str]  # RobotFrame.extra: attributes, or text
# Type, the 36 typed values (RIst X..C, RSol, AIPos A1..A6, ASPos, EIPos E1..E6, ESPos: None
# where the element is absent), Delay D, IPOC: all str (the values as their decimal text, which
# a reader converts only where it uses them). Sequence[Any]: mypy cannot type by position.
Groups = Sequence[Any]
Scanned = tuple[Groups, Extra]


def scan_rob(data: bytes) -> Scanned | None:
    """The groups and the user elements of ``data`` when it has the shape above; None for
    every other datagram. The caller checks the size and an ambiguous IPOC first."""
    if not data.isascii():
        return None
    text = data.decode()
    match = _CANONICAL.match(text)
    if match is not None:
        groups = match.groups()
        return (groups, EMPTY_MAPPING) if groups[38].strip("0") else None
    return _scan_elements(text)


def _scan_elements(text: str) -> Scanned | None:
    head = _HEAD.match(text)
    if head is None:
        return None
    g: list[str | None] = [None] * 39
    g[0] = head[1] or ""
    extra: dict[str, Mapping[str, str] | str] = {}
    token = _TOKEN.match
    pos = head.end()
    while (m := token(text, pos)) is not None:
        pos = m.end()
        kind: int = m.lastindex  # type: ignore[assignment]
        if kind < 22:  # a typed element: its tag is group kind - 6, its values the next six
            values = m.groups()
            first = _FIRST[values[kind - 7]]
            if g[first] is not None:
                return None
            g[first : first + 6] = values[kind - 6 : kind]
        elif kind < 24:  # Delay D (22) or IPOC (23)
            if g[kind + 15] is not None:
                return None
            g[kind + 15] = m[kind]
        else:
            name, attrs, content = m.group(24, 25, 26)
            if name in _RESERVED or name in extra:  # a typed tag in another shape, a repeat
                return None
            if attrs:
                pairs = _ATTR.findall(attrs)
                by_name = dict(pairs)
                if len(by_name) != len(pairs) or "xml" in attrs.lower():
                    return None  # a repeated attribute (malformed), or maybe xmlns
                extra[name] = MappingProxyType(by_name)
            else:
                extra[name] = content or ""
    ipoc = g[38]
    if ipoc is None or not ipoc.strip("0") or _TAIL.match(text, pos) is None:
        return None
    return g, MappingProxyType(extra) if extra else EMPTY_MAPPING
