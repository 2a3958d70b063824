"""Writing RSI datagrams: compact ASCII, plain decimals, escaped text, checked names.

Numbers are written with a fixed number of decimals (the ETHERNET object's Precision, 4 in
every known config) and are never clipped here: the limiter upstream bounds them. A non-finite
value raises ValueError before anything is written, so "nan" never reaches a robot.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping

_XML_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*\Z")
_ESCAPES = str.maketrans({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&apos;"})


def escape(text: str) -> str:
    """Text safe inside an element or a double-quoted attribute."""
    return text.translate(_ESCAPES)


def check_name(name: str) -> str:
    """An element or attribute name, refused unless it is a plain XML name."""
    if not _XML_NAME.match(name):
        raise ValueError(f"{name!r} is not a plain XML name")
    return name


def check_finite(values: Iterable[float], what: str) -> None:
    for value in values:
        if not math.isfinite(value):
            raise ValueError(f"non-finite value in {what}: {value!r}")


def text_elements(elements: Mapping[str, str]) -> str:
    """``<Tag>text</Tag>`` for each item, names checked and text escaped."""
    return "".join(f"<{check_name(tag)}>{escape(text)}</{tag}>" for tag, text in elements.items())


def ipoc_text(ipoc: str) -> str:
    """The IPOC as written back: verbatim when digits (the normal case), escaped otherwise."""
    return ipoc if ipoc.isdigit() else escape(ipoc)


def to_ascii(text: str) -> bytes:
    """The datagram's bytes: ASCII, anything else as a character reference (still valid XML)."""
    return text.encode("ascii", "xmlcharrefreplace")
