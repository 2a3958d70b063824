"""Sensor -> robot: the <Sen> answer (build_sen for the service, parse_sen for the emulator).

The answer is ``<Sen Type="{SENTYPE}">`` with the RKorr increment (X Y Z mm, A B C deg, 4
decimals: the ETHERNET object's Precision), an optional EStr message, an optional Stop (0/1,
wired to the STOP object to end RSI_MOVECORR()), configured fixed elements (e.g. DiO), and the
IPOC of the packet it answers. Type must equal SENTYPE or the controller discards every answer
(which ends in an RSI timeout). Built from a format template in compact ASCII with no XML
declaration: a few microseconds, against ~20 us for Element/SubElement + tostring.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import lru_cache
from types import MappingProxyType

from lxml import etree

from fvs_rsi.protocol.errors import ProtocolError
from fvs_rsi.protocol.messages import EMPTY_MAPPING, CartesianPose, SensorAnswer
from fvs_rsi.protocol.rob import read_pose
from fvs_rsi.protocol.xml_read import (
    DEFAULT_MAX_DATAGRAM,
    read_datagram,
    read_ipoc,
    type_attribute,
)
from fvs_rsi.protocol.xml_write import check_name, escape, ipoc_text, text_elements, to_ascii

_RKORR = '<RKorr X="%.4f" Y="%.4f" Z="%.4f" A="%.4f" B="%.4f" C="%.4f"/>'
_STOP = {True: "<Stop>1</Stop>", False: "<Stop>0</Stop>"}
_STOP_TEXT = {"1": True, "0": False, "TRUE": True, "FALSE": False}
_isfinite = math.isfinite


@lru_cache(maxsize=8)
def _sen_head(sentype: str) -> str:
    return f'<Sen Type="{check_name(sentype)}">'


def build_sen(answer: SensorAnswer, sentype: str) -> bytes:
    """The answer datagram. Raises ValueError on a non-finite RKorr value (nothing is built)
    or on a SENTYPE / extra tag that is not a plain XML name. Values are never clipped."""
    return sen_bytes(
        answer.ipoc, answer.rkorr.as_tuple(), answer.estr, answer.stop, answer.extra, sentype
    )


def sen_bytes(
    ipoc: str,
    rkorr: tuple[float, ...],
    estr: str | None,
    stop: bool | None,
    extra: Mapping[str, str],
    sentype: str,
) -> bytes:
    """``build_sen`` of the answer's fields (RKorr X Y Z mm, A B C deg), without building the
    SensorAnswer: what the service sends every cycle."""
    x, y, z, a, b, c = rkorr
    if not (
        _isfinite(x) and _isfinite(y) and _isfinite(z)
        and _isfinite(a) and _isfinite(b) and _isfinite(c)
    ):  # fmt: skip
        raise ValueError(f"non-finite value in RKorr: {CartesianPose(*rkorr)!r}")
    text = _sen_head(sentype)
    if estr is not None:
        text += f"<EStr>{escape(estr)}</EStr>"
    text += _RKORR % (x, y, z, a, b, c)
    if stop is not None:
        text += _STOP[bool(stop)]
    if extra:
        text += text_elements(extra)
    return to_ascii(f"{text}<IPOC>{ipoc_text(ipoc)}</IPOC></Sen>")


def parse_sen(data: bytes, max_datagram: int = DEFAULT_MAX_DATAGRAM) -> SensorAnswer:
    """One sensor datagram as a SensorAnswer (the emulator's reading of an answer).

    RKorr with all six values and IPOC are required. Stop reads 0/1 or TRUE/FALSE (RSI BOOL).
    Other elements land in ``extra``: text by tag, and attributes as "Tag.attr" (RSI's own
    naming, e.g. "Tech.T21"). Raises ProtocolError (with .ipoc when readable).
    """
    return read_datagram(data, max_datagram, _answer)


def _answer(root: etree._Element) -> SensorAnswer:
    if root.tag != "Sen":
        raise ProtocolError("root is not Sen", str(root.tag)[:32])
    rkorr: CartesianPose | None = None
    ipoc: str | None = None
    estr: str | None = None
    stop: bool | None = None
    extra: dict[str, str] = {}
    for child in root:
        name = child.tag
        if name.__class__ is not str:  # a comment or processing instruction
            continue
        if len(child):
            raise ProtocolError("nesting too deep", name)
        if name == "RKorr":
            _once(rkorr, name)
            rkorr = read_pose(child)
        elif name == "IPOC":
            _once(ipoc, name)
            ipoc = read_ipoc(child)
        elif name == "EStr":
            _once(estr, name)
            estr = child.text or ""
        elif name == "Stop":
            _once(stop, name)
            stop = _STOP_TEXT.get((child.text or "").strip().upper())
            if stop is None:
                raise ProtocolError("bad Stop", (child.text or "")[:32])
        else:
            items = [(f"{name}.{k}", v) for k, v in child.attrib.items()] or [
                (name, child.text or "")
            ]
            for key, value in items:
                _once(extra.get(key), key)
                extra[key] = value
    if ipoc is None:
        raise ProtocolError("missing IPOC")
    if rkorr is None:
        raise ProtocolError("missing RKorr")
    return SensorAnswer(
        ipoc=ipoc,
        rkorr=rkorr,
        estr=estr,
        stop=stop,
        extra=MappingProxyType(extra) if extra else EMPTY_MAPPING,
        sen_type=type_attribute(root),
    )


def _once(previous: object, name: str) -> None:
    if previous is not None:
        raise ProtocolError("duplicate element", name)
