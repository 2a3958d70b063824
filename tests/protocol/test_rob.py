"""parse_rob / build_rob: real packets, variants, hostile payloads, properties."""

from __future__ import annotations

import contextlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi.protocol.errors import ProtocolError
from fvs_rsi.protocol.messages import CartesianPose, RobotFrame
from fvs_rsi.protocol.rob import build_rob, parse_rob
from tests.protocol.samples import BILLION_LAUGHS, COMPACT, HOSTILE, KRC4_INDENTED, XXE_FILE

# --- real-format packets ---------------------------------------------------------------------


def test_compact_sample_gives_every_typed_field() -> None:
    frame = parse_rob(COMPACT)
    assert frame.ipoc == "357"
    assert frame.rob_type == "KUKA"
    assert frame.rist == CartesianPose(5.32, 6.4, 111.3, 12.2, 0.0, 12.5)
    assert frame.aipos == (8.2, 3.3, 111.67, 12.2222, -35.2, -12.5)
    assert frame.eipos == (1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0)
    assert frame.delay == 11
    assert frame.rsol is None and frame.asipos is None and frame.espos is None
    assert dict(frame.extra) == {}


def test_indented_krc4_sample_keeps_user_elements_by_tag() -> None:
    frame = parse_rob(KRC4_INDENTED)
    assert frame.ipoc == "6222796"
    assert frame.rist == CartesianPose(1350.0, 0.0, 1569.0, -180.0, 0.0, 180.0)
    assert frame.rsol == CartesianPose(1350.0, 0.0, 1569.0, 180.0, 0.0, 180.0)
    assert frame.delay == 10
    assert dict(frame.extra["MACur"]) == {  # type: ignore[arg-type]
        "A1": "-1.924", "A2": "0.734", "A3": "2.369", "A4": "0.032", "A5": "0.239", "A6": "-0.066"
    }  # fmt: skip
    assert frame.extra["POSMON"]["X"] == "0.000"  # type: ignore[index]
    assert frame.extra["DOUTS"] == "0"
    assert frame.extra["DINS"] == "0"
    assert set(frame.extra) == {"MACur", "POSMON", "DOUTS", "DINS"}


def test_crlf_and_tabs_between_elements_parse_like_the_compact_form() -> None:
    crlf = KRC4_INDENTED.replace(b"\n", b"\r\n").replace(b"<RIst", b"\t  <RIst")
    assert parse_rob(crlf) == parse_rob(KRC4_INDENTED)


def test_upper_case_type_with_external_axes() -> None:
    packet = (
        b'<Rob TYPE="KUKA"><RIst X="1" Y="2" Z="3" A="4" B="5" C="6"/>'
        b'<EIPos E1="1.5" E2="0" E3="0" E4="0" E5="0" E6="-2.25"/>'
        b'<ESPos E1="1.25" E2="0" E3="0" E4="0" E5="0" E6="-2.5"/><IPOC>4</IPOC></Rob>'
    )
    frame = parse_rob(packet)
    assert frame.rob_type == "KUKA"
    assert frame.eipos == (1.5, 0.0, 0.0, 0.0, 0.0, -2.25)
    assert frame.espos == (1.25, 0.0, 0.0, 0.0, 0.0, -2.5)


@pytest.mark.parametrize(
    "packet", [b'<Rob Type="KUKA"><IPOC>4294967296</IPOC></Rob>', b"<IPOC>4294967296</IPOC>"]
)
def test_ipoc_only_first_packet(packet: bytes) -> None:
    frame = parse_rob(packet)
    assert frame.ipoc == "4294967296"
    assert frame.rist is None and frame.aipos is None and frame.delay is None


def test_twelve_digit_ipoc_and_leading_zeros_are_kept_as_text() -> None:
    assert parse_rob(COMPACT.replace(b">357<", b">123456789012<")).ipoc == "123456789012"
    assert parse_rob(COMPACT.replace(b">357<", b">\r\n  000357 <")).ipoc == "000357"


def test_xml_declaration_comments_and_any_decimals() -> None:
    packet = (
        b'<?xml version="1.0" encoding="UTF-8"?>\n<Rob Type="KUKA"><!-- sent by KRC -->'
        b'<RIst X="1.123456789" Y="-0.5" Z="3" A="1e1" B="-0.000001" C="+7.25"/>'
        b"<IPOC>1</IPOC></Rob>"
    )
    assert parse_rob(packet).rist == CartesianPose(1.123456789, -0.5, 3.0, 10.0, -0.000001, 7.25)


def test_reordered_attributes_still_read_by_name() -> None:
    packet = b'<Rob Type="KUKA"><RIst C="6" B="5" A="4" Z="3" Y="2" X="1"/><IPOC>1</IPOC></Rob>'
    assert parse_rob(packet).rist == CartesianPose(1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


# --- bad packets: one exception type, short reason, IPOC when readable --------------------------


@pytest.mark.parametrize(
    ("packet", "reason"),
    [
        (b'<Rob><RIst X="1" Y="2" Z="3" A="4" B="5"/><IPOC>8</IPOC></Rob>', "missing value"),
        (b'<Rob><RIst X="1" Y="a" Z="3" A="4" B="5" C="6"/><IPOC>8</IPOC></Rob>',
         "non-numeric value"),
        (b'<Rob><RIst X="nan" Y="0" Z="3" A="4" B="5" C="6"/><IPOC>8</IPOC></Rob>',
         "non-finite value"),
        (b'<Rob><RIst X="1" Y="0" Z="inf" A="4" B="5" C="6"/><IPOC>8</IPOC></Rob>',
         "non-finite value"),
        (b'<Rob><AIPos A1="1" A2="2" A3="3" A4="4" A5="5" A6="-Infinity"/><IPOC>8</IPOC></Rob>',
         "non-finite value"),
        (b"<Rob><IPOC>8</IPOC></Rob><Rob/>", "malformed XML"),
        (b'<Rob><Delay D="x"/><IPOC>8</IPOC></Rob>', "non-numeric value"),
        (b"<Rob><Delay/><IPOC>8</IPOC></Rob>", "missing value"),
        (b'<Rob><Delay D="1"/><Delay D="2"/><IPOC>8</IPOC></Rob>', "duplicate element"),
        (b"<Rob><DiL>1</DiL><DiL>2</DiL><IPOC>8</IPOC></Rob>", "duplicate element"),
        (b"<Rob><DiL><x/></DiL><IPOC>8</IPOC></Rob>", "nesting too deep"),
        (b"<Sen><IPOC>8</IPOC></Sen>", "root is not Rob"),
        (b"<Rob><IPOC>8</IPOC>", "malformed XML"),
    ],
)  # fmt: skip
def test_bad_packets_raise_with_reason_and_ipoc(packet: bytes, reason: str) -> None:
    with pytest.raises(ProtocolError) as info:
        parse_rob(packet)
    assert info.value.reason == reason
    assert info.value.ipoc == "8"


@pytest.mark.parametrize(
    ("packet", "reason"),
    [
        (b'<Rob Type="KUKA"><RIst X="1" Y="2" Z="3" A="4" B="5" C="6"/></Rob>', "missing IPOC"),
        (b"<Rob><IPOC>  </IPOC></Rob>", "empty IPOC"),
        (b"<Rob><IPOC>" + b"1" * 33 + b"</IPOC></Rob>", "bad IPOC"),
        (b"", "empty datagram"),
        (b"\x00\x01\x02", "malformed XML"),
    ],
)
def test_bad_packets_without_a_readable_ipoc(packet: bytes, reason: str) -> None:
    with pytest.raises(ProtocolError) as info:
        parse_rob(packet)
    assert info.value.reason == reason
    assert info.value.ipoc is None
    assert isinstance(info.value, ValueError)


def test_size_bound_is_the_callers_max_datagram() -> None:
    assert parse_rob(COMPACT, max_datagram=len(COMPACT)).ipoc == "357"
    with pytest.raises(ProtocolError) as info:
        parse_rob(COMPACT, max_datagram=len(COMPACT) - 1)
    assert info.value.reason == "datagram too large"
    assert info.value.ipoc == "357"


# --- hostile payloads: refused (tables in samples.py; how fast: benchmarks/bench_hostile.py) --


@pytest.mark.parametrize("name", list(HOSTILE))
def test_hostile_payload_is_refused_fast(name: str) -> None:
    payload, max_datagram, reason = HOSTILE[name]
    with pytest.raises(ProtocolError) as info:
        parse_rob(payload, max_datagram=max_datagram)
    assert info.value.reason == reason


def test_the_parser_itself_never_expands_or_fetches_entities() -> None:
    # Defence in depth behind the DOCTYPE scan: the shared parser, fed an entity payload
    # directly, leaves the reference unexpanded instead of reading the file.
    from lxml import etree

    from fvs_rsi.protocol.xml_read import _PARSER

    root = etree.fromstring(XXE_FILE, _PARSER)
    assert "root:" not in etree.tostring(root).decode()


def test_hostile_payloads_with_an_ipoc_still_carry_it() -> None:
    with pytest.raises(ProtocolError) as info:
        parse_rob(BILLION_LAUGHS)
    assert info.value.ipoc == "77"


# --- build_rob (emulator side) and properties ---------------------------------------------------


def test_build_rob_is_compact_and_parses_back() -> None:
    frame = parse_rob(KRC4_INDENTED)
    data = build_rob(frame)
    assert b"\n" not in data and b" />" not in data and not data.startswith(b"<?xml")
    assert data.startswith(b'<Rob Type="KUKA"><RIst X="1350.0000" Y="0.0000"')
    assert data.endswith(b"<IPOC>6222796</IPOC></Rob>")
    assert parse_rob(data) == frame


def test_build_rob_refuses_non_finite_values() -> None:
    with pytest.raises(ValueError, match="non-finite"):
        build_rob(RobotFrame(ipoc="1", rist=CartesianPose(0, 0, float("nan"), 0, 0, 0)))
    with pytest.raises(ValueError, match="AIPos needs 6"):
        build_rob(RobotFrame(ipoc="1", aipos=(1.0, 2.0)))


finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e7, max_value=1e7)
six = st.tuples(finite, finite, finite, finite, finite, finite)


@settings(max_examples=200, deadline=None)
@given(pose=six, axes=six, ipoc=st.integers(min_value=1, max_value=10**15))
def test_any_finite_frame_round_trips_to_four_decimals(
    pose: tuple[float, ...], axes: tuple[float, ...], ipoc: int
) -> None:
    frame = RobotFrame(ipoc=str(ipoc), rist=CartesianPose(*pose), aipos=axes, delay=3)
    back = parse_rob(build_rob(frame))
    assert back.ipoc == str(ipoc)
    assert back.rist is not None and back.aipos is not None
    for sent, got in zip(pose + axes, back.rist.as_tuple() + back.aipos, strict=True):
        assert got == float(f"{sent:.4f}")
        assert abs(got - sent) <= 0.5e-4 * (1 + 1e-9) + abs(sent) * 1e-15


@settings(max_examples=300, deadline=None)
@given(data=st.binary(max_size=600))
def test_arbitrary_bytes_raise_only_protocol_error(data: bytes) -> None:
    with contextlib.suppress(ProtocolError):
        parse_rob(data)


@settings(max_examples=300, deadline=None)
@given(
    start=st.integers(min_value=0, max_value=len(COMPACT)),
    length=st.integers(min_value=0, max_value=20),
    junk=st.binary(max_size=20)
    | st.text(alphabet="<>/=\"'&;!? \r\nRobIPOC0123456789.-eE").map(str.encode),
)
def test_mutated_packets_raise_only_protocol_error(start: int, length: int, junk: bytes) -> None:
    # Arbitrary bytes rarely get past the XML parser; splicing junk into a real packet reaches
    # the value readers too.
    data = COMPACT[:start] + junk + COMPACT[start + length :]
    try:
        frame = parse_rob(data)
    except ProtocolError:
        return
    assert frame.ipoc


# --- the IPOC comes from exactly one place (issue #13) -----------------------------------------

RIST = b'<RIst X="1" Y="2" Z="3" A="4" B="5" C="6"/>'


@pytest.mark.parametrize(
    ("packet", "candidates"),
    [
        (b"<Rob><IPOC>8</IPOC><IPOC>9</IPOC></Rob>", ("8", "9")),
        (b"<Rob>" + RIST + b"<!-- <IPOC>5</IPOC> --><IPOC>8</IPOC></Rob>", ("5", "8")),
        (
            b"<Rob>" + RIST + b"<DiL><![CDATA[<IPOC>5</IPOC>]]></DiL><IPOC>8</IPOC></Rob>",
            ("5", "8"),
        ),
        (b"<Rob>" + RIST + b"<IPOC><![CDATA[8]]></IPOC></Rob>", ()),
        (b"<Rob>" + RIST + b"<DiL><IPOC>5</IPOC></DiL><IPOC>8</IPOC></Rob>", ("5", "8")),
        (b"<Rob>" + RIST + b"<DiL>IPOC</DiL><IPOC>8</IPOC></Rob>", ("8",)),
    ],
)
def test_an_ipoc_in_a_comment_cdata_nested_or_twice_is_ambiguous(packet, candidates) -> None:
    with pytest.raises(ProtocolError) as info:
        parse_rob(packet)
    assert info.value.reason == "ambiguous IPOC"
    assert info.value.ipoc is None  # never echo one of them
    assert info.value.candidates == candidates


@pytest.mark.parametrize("text", [b"0", b"000", b"-5", b"+5", b"5.0", b"1_0", b"5e3", b"\xd9\xa3"])
def test_an_ipoc_is_plain_ascii_digits_and_not_zero(text: bytes) -> None:
    with pytest.raises(ProtocolError) as info:
        parse_rob(b"<Rob>" + RIST + b"<IPOC>" + text + b"</IPOC></Rob>")
    assert info.value.reason == "bad IPOC"
