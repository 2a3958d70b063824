"""Robot -> sensor: the <Rob> datagram (parse_rob for the service, build_rob for the emulator).

What the robot sends is whatever the SEND list of its RSI_EthernetConfig.xml names, plus the
IPOC. Known elements become typed fields (RIst, RSol: X Y Z mm, A B C deg; AIPos/ASPos: A1..A6
deg; EIPos/ESPos: E1..E6; Delay D: the robot's count of late answers); every other element is
kept by tag in ``extra`` so user SEND tags (DiL, Digout.o1, Tech.C1x, MACur, POSMON, ...) reach
the application. Accepted on the way in: ``Type=`` or ``TYPE=``, whitespace and CRLF between
elements, any number of decimals, an optional XML declaration, comments, and the IPOC-only
first packet of older RSI versions, either as ``<Rob ...><IPOC>n</IPOC></Rob>`` or as a bare
``<IPOC>n</IPOC>``.

Any other shape raises ProtocolError; it carries the IPOC when the bytes still show one, so
the service can answer that IPOC with a zero correction.
"""

from __future__ import annotations

from types import MappingProxyType

from lxml import etree

from fvs_rsi.protocol.errors import ProtocolError
from fvs_rsi.protocol.messages import EMPTY_MAPPING, CartesianPose, RobotFrame
from fvs_rsi.protocol.xml_read import (
    DEFAULT_MAX_DATAGRAM,
    parse_root,
    read_int,
    read_ipoc,
    read_numbers,
    scan_ipoc,
    type_attribute,
)
from fvs_rsi.protocol.xml_write import check_finite, check_name, escape, ipoc_text, to_ascii

POSE_NAMES = ("X", "Y", "Z", "A", "B", "C")
AXIS_NAMES = ("A1", "A2", "A3", "A4", "A5", "A6")
EXTERNAL_NAMES = ("E1", "E2", "E3", "E4", "E5", "E6")

# wire tag -> (RobotFrame field, attribute names); poses become CartesianPose, axes tuples
_POSES = {"RIst": "rist", "RSol": "rsol"}
_AXES = {
    "AIPos": ("aipos", AXIS_NAMES),
    "ASPos": ("asipos", AXIS_NAMES),
    "EIPos": ("eipos", EXTERNAL_NAMES),
    "ESPos": ("espos", EXTERNAL_NAMES),
}


def parse_rob(data: bytes, max_datagram: int = DEFAULT_MAX_DATAGRAM) -> RobotFrame:
    """One robot datagram as a RobotFrame; ProtocolError (with .ipoc when readable) if bad."""
    try:
        return _frame(parse_root(data, max_datagram))
    except ProtocolError as err:
        if err.ipoc is None:
            err.ipoc = scan_ipoc(data)
        raise


def _frame(root: etree._Element) -> RobotFrame:
    tag = root.tag
    if tag == "IPOC":  # the bare IPOC-only first packet
        return RobotFrame(ipoc=read_ipoc(root), rob_type="")
    if tag != "Rob":
        raise ProtocolError("root is not Rob", str(tag)[:32])
    fields: dict[str, object] = {}
    extra: dict[str, object] = {}
    ipoc: str | None = None
    for child in root:
        name = child.tag
        if name.__class__ is not str:  # a comment or processing instruction
            continue
        if len(child):
            raise ProtocolError("nesting too deep", name)
        if name in _POSES:
            key = _POSES[name]
            if key in fields:
                raise ProtocolError("duplicate element", name)
            fields[key] = CartesianPose(*read_numbers(child, POSE_NAMES))
        elif name in _AXES:
            key, names = _AXES[name]
            if key in fields:
                raise ProtocolError("duplicate element", name)
            fields[key] = read_numbers(child, names)
        elif name == "Delay":
            if "delay" in fields:
                raise ProtocolError("duplicate element", name)
            fields["delay"] = read_int(child.get("D"), "Delay.D")
        elif name == "IPOC":
            if ipoc is not None:
                raise ProtocolError("duplicate element", name)
            ipoc = read_ipoc(child)
        else:
            if name in extra:
                raise ProtocolError("duplicate element", name)
            attrib = child.attrib
            extra[name] = MappingProxyType(dict(attrib)) if attrib else (child.text or "")
    if ipoc is None:
        raise ProtocolError("missing IPOC")
    return RobotFrame(
        ipoc=ipoc,
        rob_type=type_attribute(root),
        extra=MappingProxyType(extra) if extra else EMPTY_MAPPING,
        **fields,  # type: ignore[arg-type]
    )


def build_rob(frame: RobotFrame, precision: int = 4) -> bytes:
    """The robot's datagram for ``frame``: compact, ``precision`` decimals (ETHERNET Precision).

    Element order follows what a KR C4 sends: poses, axes, Delay, user elements, IPOC.
    Raises ValueError on a non-finite value or a tag that is not a plain XML name.
    """
    parts = [f'<Rob Type="{escape(frame.rob_type)}">']
    for tag, field_name in _POSES.items():
        pose: CartesianPose | None = getattr(frame, field_name)
        if pose is not None:
            parts.append(_attrs_element(tag, POSE_NAMES, pose.as_tuple(), precision))
    for tag, (field_name, names) in _AXES.items():
        axes: tuple[float, ...] | None = getattr(frame, field_name)
        if axes is not None:
            if len(axes) != len(names):
                raise ValueError(f"{tag} needs {len(names)} values, got {len(axes)}")
            parts.append(_attrs_element(tag, names, axes, precision))
    if frame.delay is not None:
        parts.append(f'<Delay D="{int(frame.delay)}"/>')
    for tag, value in frame.extra.items():
        check_name(tag)
        if isinstance(value, str):
            parts.append(f"<{tag}>{escape(value)}</{tag}>")
        else:
            attrs = "".join(f' {check_name(k)}="{escape(v)}"' for k, v in value.items())
            parts.append(f"<{tag}{attrs}/>")
    parts.append(f"<IPOC>{ipoc_text(frame.ipoc)}</IPOC></Rob>")
    return to_ascii("".join(parts))


def _attrs_element(tag: str, names: tuple[str, ...], values: tuple[float, ...], prec: int) -> str:
    check_finite(values, tag)
    attrs = "".join(
        f' {name}="{value:.{prec}f}"' for name, value in zip(names, values, strict=True)
    )
    return f"<{tag}{attrs}/>"
