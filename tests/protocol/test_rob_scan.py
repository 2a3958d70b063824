"""scan_rob, the fast reading of real controllers' packets, against the full parser (lxml and the
element walk, the spec): the packets of every real style take it, and for every packet, real,
odd or broken, parse_rob and parse_rob_cycle give what the full parser gives, or its error."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi.protocol.rob import parse_rob, parse_rob_cycle
from fvs_rsi.protocol.rob_scan import scan_rob
from tests.protocol.samples import COMPACT, KRC4_INDENTED
from tests.protocol.test_rob_fast_path import cycle_of_frame, full_parser, outcome

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))
from independent_robot import _STYLES  # the benchmark's client: it shares no project code

POSE = ["X", "Y", "Z", "A", "B", "C"]
TYPED = {
    "RIst": POSE,
    "RSol": POSE,
    "AIPos": ["A1", "A2", "A3", "A4", "A5", "A6"],
    "ASPos": ["A1", "A2", "A3", "A4", "A5", "A6"],
    "EIPos": ["E1", "E2", "E3", "E4", "E5", "E6"],
    "ESPos": ["E1", "E2", "E3", "E4", "E5", "E6"],
}
# User elements of real SEND lists (shared/reference/rsi.md): attributes or text.
USER = {
    "MACur": ["A1", "A2", "A3", "A4", "A5", "A6"],
    "POSMON": POSE,
    "Digout": ["o1", "o2", "o3"],
    "Tech.C1": ["C11", "C12"],
    "DOUTS": None,
    "DINS": None,
    "DiL": None,
}
DECLARATIONS = [
    "",
    '<?xml version="1.0"?>',
    '<?xml version="1.0" encoding="UTF-8"?>',
    "<?xml version='1.0' encoding='utf-8' standalone='yes' ?>",
]
SPACE = st.sampled_from(["", "", "\n", "\r\n", "\r\n  ", "\t", " "])
values = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6)
ipocs = st.from_regex(r"\A[1-9][0-9]{0,18}\Z")


@st.composite
def real_elements(draw: st.DrawFn) -> tuple[str, str, list[str]]:
    """A packet as a real controller, simulator or sensor program writes it: declaration and
    <Rob ...> head, its children (typed, Delay, user elements, IPOC) in some order."""
    places = draw(st.integers(0, 8))
    gap = draw(st.sampled_from(["", " "]))  # before /> (" />" as some simulators write)
    children = []
    for tag in draw(st.lists(st.sampled_from(sorted(TYPED)), unique=True)):
        attrs = "".join(f' {n}="{draw(values):.{places}f}"' for n in TYPED[tag])
        children.append(f"<{tag}{attrs}{gap}/>")
    for tag in draw(st.lists(st.sampled_from(sorted(USER)), unique=True)):
        names = USER[tag]
        if names is None:
            text = draw(st.sampled_from(["0", "1", "", "on off", "7\n8"]))
            children.append(
                f"<{tag}>{text}</{tag}>" if text or draw(st.booleans()) else f"<{tag}/>"
            )
        else:
            attrs = "".join(f' {n}="{draw(values):.3f}"' for n in names)
            children.append(f"<{tag}{attrs}{gap}/>")
    if draw(st.booleans()):
        children.append(f'<Delay D="{draw(st.integers(0, 10**6))}"{gap}/>')
    children = draw(st.permutations(children))
    children.append(f"<IPOC>{draw(ipocs)}</IPOC>")
    children = draw(st.permutations(children))
    rob_type = draw(st.sampled_from(['Type="KUKA"', 'TYPE="KUKA"', 'Type="ImFree"', ""]))
    head = draw(st.sampled_from(DECLARATIONS)) + draw(SPACE) + "<Rob" + " " * bool(rob_type)
    return head + rob_type + ">", draw(SPACE), children


def joined(head: str, space: str, children: list[str], tail: str = "</Rob>") -> bytes:
    return (head + "".join(space + c for c in children) + space + tail + space).encode()


def same_reading(data: bytes) -> None:
    assert outcome(parse_rob, data) == outcome(full_parser, data)
    assert outcome(parse_rob_cycle, data) == outcome(cycle_of_frame, data)


@settings(max_examples=1500, deadline=None)
@given(real_elements())
def test_real_style_packets_take_the_scan_and_read_as_the_full_parser(
    packet: tuple[str, str, list[str]],
) -> None:
    data = joined(*packet)
    assert scan_rob(data) is not None, data
    same_reading(data)


# What a user element may hold that XML reads otherwise than it is written (CR read as LF, a
# tab in an attribute read as a space, references, markup), or that is no plain ASCII.
odd_text = st.text(alphabet="a0 .-\t\r\n&;<>\"'=/]\x7f\x0cé#x", max_size=8)


@settings(max_examples=1500, deadline=None)
@given(real_elements(), st.sampled_from(sorted(USER)), odd_text, st.booleans(), st.data())
def test_user_elements_with_odd_values_read_as_the_full_parser_reads_them(
    packet: tuple[str, str, list[str]], tag: str, value: str, as_text: bool, data: st.DataObject
) -> None:
    head, space, children = packet
    element = f"<{tag}>{value}</{tag}>" if as_text else f'<{tag} v="{value}"/>'
    children = [c for c in children if not c.startswith(f"<{tag}")]
    children.insert(data.draw(st.integers(0, len(children))), element)
    same_reading(joined(head, space, children))


MUTATIONS = ["swap", "duplicate", "nest", "drop", "truncate", "attribute", "junk"]


@settings(max_examples=3000, deadline=None)
@given(real_elements(), st.sampled_from(MUTATIONS), st.data())
def test_mutated_packets_read_as_the_full_parser_reads_them(
    packet: tuple[str, str, list[str]], mutation: str, data: st.DataObject
) -> None:
    head, space, children = packet
    n = len(children)
    i = data.draw(st.integers(0, n - 1))
    j = data.draw(st.integers(0, n - 1))
    kids = list(children)
    if mutation == "swap":
        kids[i], kids[j] = kids[j], kids[i]
    elif mutation == "duplicate":
        kids.insert(j, kids[i])
    elif mutation == "nest":  # one child inside another, or inside a typed element
        inner = kids.pop(i) if n > 1 else "<DiL>0</DiL>"
        outer = kids[j % len(kids)] if kids else "<RIst/>"
        if outer.endswith("/>"):
            tag = outer[1:].split(" ")[0].split("/")[0]
            outer = outer[:-2].rstrip() + ">" + inner + f"</{tag}>"
        else:
            cut = outer.index(">") + 1
            outer = outer[:cut] + inner + outer[cut:]
        kids[j % len(kids)] = outer
    elif mutation == "drop":
        kids.pop(i)
    elif mutation == "attribute":  # a repeated, missing, spaced or namespaced attribute
        child = kids[i]
        if " " in child:
            name, _, rest = child.partition(" ")
            attr = rest.split(" ")[0].split("/")[0]
            edit = data.draw(
                st.sampled_from(
                    [
                        f"{name} {attr} {rest}",
                        f"{name} {rest.partition(' ')[2] or '/>'}",
                        f"{name}  {rest}",
                        f"{name} {attr.replace('=', ' = ')} {rest}",
                        f'{name} xmlns="u" {rest}',
                        f'{name} xmlns:a="u" a:{rest}',
                    ]
                )
            )
            kids[i] = edit
    raw = joined(head, space, kids)
    if mutation == "truncate":
        raw = raw[: data.draw(st.integers(0, len(raw)))]
    elif mutation == "junk":
        start = data.draw(st.integers(0, len(raw)))
        junk = data.draw(
            st.sampled_from(
                [b"&amp;", b"&#49;", b"<!-- c -->", b"<![CDATA[1]]>", b"<?pi?>", b"\xc3\xa9",
                 b"\x00", b"\f", b"\r", b"]]>", b"<", b">", b'"', b"'", b"=", b"/", b" ", b"0",
                 b"-", b".", b"e5", b"+", b"_", b":", b"nan", b"inf", b"<a/>", b"</Rob>"]
            )
            | st.binary(max_size=6)
        )  # fmt: skip
        raw = raw[:start] + junk + raw[start + data.draw(st.integers(0, 4)) :]
    same_reading(raw)


@pytest.mark.parametrize(
    "data",
    [
        COMPACT,
        KRC4_INDENTED,
        KRC4_INDENTED.replace(b"\n", b"\r\n"),
        *[
            style.format(1400.123456, -0.5, 1200.0, 0.1, -0.25, 179.9, 3, 1000004).encode()
            for style in _STYLES
        ],
    ],
    ids=["compact", "krc4-print", "krc4-print-crlf", "client-compact", "client-xml", "client-user"],
)
def test_every_real_style_takes_the_scan(data: bytes) -> None:
    """A regression of any of these to lxml would double its cost: the scan reads each, as the
    full parser reads it."""
    assert scan_rob(data) is not None
    same_reading(data)
    assert parse_rob(data) == full_parser(data)


def test_the_print_style_keeps_the_user_elements() -> None:
    scanned = scan_rob(KRC4_INDENTED)
    assert scanned is not None
    groups, extra = scanned
    assert groups[38] == "6222796" and groups[37] == "10" and groups[1] == "1350.000"
    assert dict(extra["MACur"])["A6"] == "-0.066"  # type: ignore[index]
    assert extra["DOUTS"] == "0" and extra["DINS"] == "0"


@pytest.mark.parametrize(
    "data",
    [
        b'<Rob><RIst X="1" Y="2" Z="3" A="4" B="5" C="6"/><RIst X="1" Y="2" Z="3" A="4" B="5"'
        b' C="6"/><IPOC>5</IPOC></Rob>',
        b"<Rob><DiL>0</DiL><DiL>1</DiL><IPOC>5</IPOC></Rob>",
        b"<Rob><DiL><a/></DiL><IPOC>5</IPOC></Rob>",
        b'<Rob><Digout o1="0" o1="1"/><IPOC>5</IPOC></Rob>',
        b'<Rob><Delay D="1"/><Delay D="2"/><IPOC>5</IPOC></Rob>',
        b'<Rob><RIst X="1" Y="2" Z="3" A="4" B="5"/><IPOC>5</IPOC></Rob>',
        b"<Rob><IPOC>0000</IPOC></Rob>",
        b"<Rob><DiL>&amp;</DiL><IPOC>5</IPOC></Rob>",
        b'<Rob><DiL xmlns="u"/><IPOC>5</IPOC></Rob>',
        b"<Rob><a:DiL/><IPOC>5</IPOC></Rob>",
        b"<Rob><DiL>]]></DiL><IPOC>5</IPOC></Rob>",
        b' <?xml version="1.0"?><Rob><IPOC>5</IPOC></Rob>',
        b"<Rob><IPOC>5</IPOC></Rob><Rob/>",
        b"<Rob><IPOC>5</IPOC>",
    ],
)
def test_what_the_full_parser_refuses_or_reads_otherwise_is_left_to_it(data: bytes) -> None:
    assert scan_rob(data) is None
    same_reading(data)


def test_no_input_makes_the_scan_backtrack() -> None:
    """Digit runs that split many ways between a number's parts, with the packet failing at the
    end: an ambiguous pattern would try every split of every value (~15**6 tries)."""
    values = "".join(f' {n}="{"1" * 40}"' for n in POSE)
    data = f'<Rob Type="K"><RIst{values} x/><IPOC>4</IPOC></Rob>'.encode()
    start = time.process_time()
    assert scan_rob(data) is None
    assert time.process_time() - start < 0.5
