"""Robot -> sensor: the <Rob> datagram (parse_rob for the service, build_rob for the emulator).

What the robot sends is whatever the SEND list of its RSI_EthernetConfig.xml names, plus the
IPOC. Known elements become typed fields (RIst, RSol: X Y Z mm, A B C deg; AIPos/ASPos: A1..A6
deg; EIPos/ESPos: E1..E6; Delay D: the robot's count of late answers); every other element is
kept by tag in ``extra`` so user SEND tags (DiL, Digout.o1, Tech.C1x, MACur, POSMON, ...) reach
the application. Accepted on the way in: ``Type=`` or ``TYPE=``, whitespace and CRLF between
elements, any number of decimals, an optional XML declaration, comments, and the IPOC-only
first packet of older RSI versions, either as ``<Rob ...><IPOC>n</IPOC></Rob>`` or as a bare
``<IPOC>n</IPOC>``. The packets real controllers send are read without lxml by rob_scan's
regexes, which leave every packet they cannot prove they read alike to the full parser here.

Any other shape raises ProtocolError; it carries the IPOC when the bytes still show one, so
the service can answer that IPOC with a zero correction.
"""

from __future__ import annotations

from types import MappingProxyType

from lxml import etree

from fvs_rsi.protocol.errors import ProtocolError
from fvs_rsi.protocol.messages import EMPTY_MAPPING, CartesianPose, RobotFrame
from fvs_rsi.protocol.rob_scan import (
    AXIS_NAMES,
    EXTERNAL_NAMES,
    POSE_NAMES,
    TYPED,
    Groups,
    Scanned,
    scan_rob,
)
from fvs_rsi.protocol.xml_read import (
    DEFAULT_MAX_DATAGRAM,
    ambiguous_ipoc,
    ipoc_candidates,
    read_counter_ipoc,
    read_datagram,
    read_int,
    read_numbers,
    type_attribute,
)
from fvs_rsi.protocol.xml_write import check_finite, check_name, escape, ipoc_text, to_ascii


def read_pose(element: etree._Element) -> CartesianPose:
    return CartesianPose(*read_numbers(element, POSE_NAMES))


def _read_axes(element: etree._Element) -> tuple[float, ...]:
    return read_numbers(element, AXIS_NAMES)


def _read_external(element: etree._Element) -> tuple[float, ...]:
    return read_numbers(element, EXTERNAL_NAMES)


def _read_delay(element: etree._Element) -> int:
    return read_int(element.get("D"), "Delay.D")


# The typed elements, in RobotFrame's field order after ipoc and rob_type: wire tag -> slot.
_TYPED = (*(tag for tag, _ in TYPED), "Delay")
_SLOT = {tag: slot for slot, tag in enumerate(_TYPED)}
_READERS = (
    read_pose,
    read_pose,
    _read_axes,
    _read_axes,
    _read_external,
    _read_external,
    _read_delay,
)


def parse_rob(data: bytes, max_datagram: int = DEFAULT_MAX_DATAGRAM) -> RobotFrame:
    """One robot datagram as a RobotFrame; ProtocolError (with .ipoc when readable) if bad.

    The IPOC comes from exactly one place, the ``<IPOC>`` child of ``<Rob>``: a datagram with a
    second IPOC tag anywhere (a duplicate, one in a comment or a nested element) or with CDATA
    is refused as ambiguous, its IPOC-looking values in ``candidates``.
    """
    scanned = _scan(data, max_datagram)
    if scanned is None:
        return read_datagram(data, max_datagram, _frame)
    g, extra = scanned
    return RobotFrame(
        g[38],
        g[0],
        None if g[1] is None else CartesianPose(*map(float, g[1:7])),
        None if g[7] is None else CartesianPose(*map(float, g[7:13])),
        _numbers(g, 13),
        _numbers(g, 19),
        _numbers(g, 25),
        _numbers(g, 31),
        None if g[37] is None else int(g[37]),
        extra,
    )


Pose6 = tuple[float, float, float, float, float, float]


def parse_rob_cycle(
    data: bytes, max_datagram: int = DEFAULT_MAX_DATAGRAM
) -> tuple[str, Pose6 | None, int | None]:
    """What the service's cycle reads of a robot datagram: IPOC, RIst (X Y Z mm, A B C deg)
    and Delay D, exactly as ``parse_rob`` reads them (the same errors too), without building
    the RobotFrame: a scanned packet goes from its groups straight to these three."""
    scanned = _scan(data, max_datagram)
    if scanned is None:
        frame = read_datagram(data, max_datagram, _frame)
        rist = frame.rist
        return frame.ipoc, None if rist is None else rist.as_tuple(), frame.delay
    g = scanned[0]
    if g[1] is None:
        pose = None
    else:
        x, y, z, a, b, c = map(float, g[1:7])
        pose = (x, y, z, a, b, c)
    return g[38], pose, None if g[37] is None else int(g[37])


def _scan(data: bytes, max_datagram: int) -> Scanned | None:
    """scan_rob's reading of a datagram within the size limit; None for every other packet,
    which the full parser then reads (or refuses). An ambiguous IPOC is refused here, before
    either reading, as the full parser refuses it."""
    if len(data) > max_datagram:
        return None
    if ambiguous_ipoc(data):
        raise ProtocolError("ambiguous IPOC", candidates=ipoc_candidates(data))
    return scan_rob(data)


def _numbers(g: Groups, i: int) -> tuple[float, ...] | None:
    return None if g[i] is None else tuple(map(float, g[i : i + 6]))


def _frame(root: etree._Element) -> RobotFrame:
    tag = root.tag
    if tag == "IPOC":  # the bare IPOC-only first packet
        return RobotFrame(ipoc=read_counter_ipoc(root), rob_type="")
    if tag != "Rob":
        raise ProtocolError("root is not Rob", str(tag)[:32])
    typed: list[object] = [None] * len(_TYPED)
    extra: dict[str, object] = {}
    ipoc: str | None = None
    for child in root:
        name = child.tag
        if name.__class__ is not str:  # a comment or processing instruction
            continue
        if len(child):
            raise ProtocolError("nesting too deep", name)
        slot = _SLOT.get(name)
        if slot is not None:
            if typed[slot] is not None:
                raise ProtocolError("duplicate element", name)
            typed[slot] = _READERS[slot](child)
        elif name == "IPOC":
            if ipoc is not None:
                raise ProtocolError("duplicate element", name)
            ipoc = read_counter_ipoc(child)
        else:
            if name in extra:
                raise ProtocolError("duplicate element", name)
            attrib = child.attrib
            extra[name] = MappingProxyType(dict(attrib)) if attrib else (child.text or "")
    if ipoc is None:
        raise ProtocolError("missing IPOC")
    # typed holds one value per optional field, in field order: mypy cannot count a list.
    return RobotFrame(  # type: ignore[call-arg]
        ipoc,
        type_attribute(root),
        *typed,  # type: ignore[arg-type]
        MappingProxyType(extra) if extra else EMPTY_MAPPING,
    )


def build_rob(frame: RobotFrame, precision: int = 4) -> bytes:
    """The robot's datagram for ``frame``: compact, ``precision`` decimals (ETHERNET Precision).

    Element order follows what a KR C4 sends: poses, axes, Delay, user elements, IPOC.
    Raises ValueError on a non-finite value or a tag that is not a plain XML name.
    """
    parts = [f'<Rob Type="{escape(frame.rob_type)}">']
    poses = (("RIst", frame.rist), ("RSol", frame.rsol))
    for tag, pose in poses:
        if pose is not None:
            parts.append(_attrs_element(tag, POSE_NAMES, pose.as_tuple(), precision))
    axes = (
        ("AIPos", AXIS_NAMES, frame.aipos),
        ("ASPos", AXIS_NAMES, frame.asipos),
        ("EIPos", EXTERNAL_NAMES, frame.eipos),
        ("ESPos", EXTERNAL_NAMES, frame.espos),
    )
    for tag, names, values in axes:
        if values is not None:
            if len(values) != len(names):
                raise ValueError(f"{tag} needs {len(names)} values, got {len(values)}")
            parts.append(_attrs_element(tag, names, values, precision))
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


def _attrs_element(tag: str, names: list[str], values: tuple[float, ...], prec: int) -> str:
    check_finite(values, tag)
    attrs = "".join(
        f' {name}="{value:.{prec}f}"' for name, value in zip(names, values, strict=True)
    )
    return f"<{tag}{attrs}/>"
