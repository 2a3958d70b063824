"""build_sen / parse_sen: the answer's exact bytes, its refusals, and the round trip."""

from __future__ import annotations

import contextlib
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi.protocol.errors import ProtocolError
from fvs_rsi.protocol.messages import ZERO_POSE, CartesianPose, SensorAnswer
from fvs_rsi.protocol.sen import build_sen, parse_sen
from tests.protocol.samples import SEN_SAMPLE


def test_zero_answer_is_byte_for_byte_the_reference_sample() -> None:
    answer = SensorAnswer(ipoc="6222796", rkorr=ZERO_POSE, estr="message")
    assert build_sen(answer, "ImFree") == SEN_SAMPLE


def test_answer_is_compact_ascii_with_four_decimals_and_the_ipoc_echo() -> None:
    rkorr = CartesianPose(1.23456, -0.00004, 12345.678951, -179.99999, 0.5, 2.0)
    data = build_sen(SensorAnswer(ipoc="123456789012", rkorr=rkorr), "Custom_1")
    assert data == (
        b'<Sen Type="Custom_1"><RKorr X="1.2346" Y="-0.0000" Z="12345.6790" A="-180.0000"'
        b' B="0.5000" C="2.0000"/><IPOC>123456789012</IPOC></Sen>'
    )
    data.decode("ascii")


def test_large_values_are_written_not_clipped() -> None:
    data = build_sen(SensorAnswer("1", CartesianPose(1e6, -2e6, 0, 720.0, 0, 0)), "ImFree")
    assert b'X="1000000.0000" Y="-2000000.0000"' in data and b'A="720.0000"' in data


@pytest.mark.parametrize("field", ["x_mm", "y_mm", "z_mm", "a_deg", "b_deg", "c_deg"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_rkorr_raises_before_anything_is_built(field: str, bad: float) -> None:
    values = dict.fromkeys(["x_mm", "y_mm", "z_mm", "a_deg", "b_deg", "c_deg"], 0.0)
    values[field] = bad
    with pytest.raises(ValueError, match="non-finite"):
        build_sen(SensorAnswer("5", CartesianPose(**values)), "ImFree")


def test_stop_estr_and_extra_elements() -> None:
    answer = SensorAnswer("9", ZERO_POSE, estr="a<b & c", stop=True, extra={"DiO": "3"})
    data = build_sen(answer, "ImFree")
    assert b"<EStr>a&lt;b &amp; c</EStr>" in data
    assert b"<Stop>1</Stop><DiO>3</DiO><IPOC>9</IPOC></Sen>" in data
    assert b"<Stop>0</Stop>" in build_sen(SensorAnswer("9", ZERO_POSE, stop=False), "ImFree")
    assert b"Stop" not in build_sen(SensorAnswer("9", ZERO_POSE), "ImFree")
    back = parse_sen(data)
    assert back.estr == "a<b & c" and back.stop is True and dict(back.extra) == {"DiO": "3"}


def test_non_ascii_text_becomes_character_references() -> None:
    data = build_sen(SensorAnswer("9", ZERO_POSE, estr="Größe"), "ImFree")
    assert b"<EStr>Gr&#246;&#223;e</EStr>" in data
    assert parse_sen(data).estr == "Größe"


@pytest.mark.parametrize("sentype", ["", "Im Free", 'a"b', "<x>"])
def test_sentype_must_be_a_plain_name(sentype: str) -> None:
    with pytest.raises(ValueError, match="plain XML name"):
        build_sen(SensorAnswer("1", ZERO_POSE), sentype)


def test_extra_tag_must_be_a_plain_name() -> None:
    with pytest.raises(ValueError, match="plain XML name"):
        build_sen(SensorAnswer("1", ZERO_POSE, extra={"Di O": "1"}), "ImFree")


def test_non_digit_ipoc_is_escaped_not_injected() -> None:
    data = build_sen(SensorAnswer("1</IPOC><Stop>1", ZERO_POSE), "ImFree")
    assert b"<Stop>" not in data
    assert parse_sen(data).ipoc == "1</IPOC><Stop>1"


def test_parse_sen_reads_the_sample_and_variants() -> None:
    answer = parse_sen(SEN_SAMPLE)
    assert answer == SensorAnswer("6222796", ZERO_POSE, estr="message", sen_type="ImFree")
    pretty = b'<Sen TYPE="ImFree">\r\n  <RKorr X="1" Y="2" Z="3" A="4" B="5" C="6" />\r\n'
    pretty += b'  <Stop>TRUE</Stop>\r\n  <Tech T21="1.5" T22="2"/>\r\n  <IPOC>4</IPOC>\r\n</Sen>'
    answer = parse_sen(pretty)
    assert answer.rkorr == CartesianPose(1, 2, 3, 4, 5, 6)
    assert answer.stop is True
    assert dict(answer.extra) == {"Tech.T21": "1.5", "Tech.T22": "2"}


@pytest.mark.parametrize(
    ("packet", "reason"),
    [
        (b'<Sen Type="ImFree"><IPOC>4</IPOC></Sen>', "missing RKorr"),
        (b'<Sen><RKorr X="1" Y="2" Z="3" A="4" B="5" C="x"/><IPOC>4</IPOC></Sen>',
         "non-numeric value"),
        (b'<Sen><RKorr X="1" Y="2" Z="3" A="4" B="5" C="6"/><Stop>2</Stop><IPOC>4</IPOC></Sen>',
         "bad Stop"),
        (b'<Sen><RKorr X="1" Y="2" Z="3" A="4" B="5" C="6"/><RKorr X="1" Y="2" Z="3" A="4" B="5"'
         b' C="6"/><IPOC>4</IPOC></Sen>', "duplicate element"),
        (b'<Rob><IPOC>4</IPOC></Rob>', "root is not Sen"),
    ],
)  # fmt: skip
def test_parse_sen_refusals_carry_the_ipoc(packet: bytes, reason: str) -> None:
    with pytest.raises(ProtocolError) as info:
        parse_sen(packet)
    assert info.value.reason == reason
    assert info.value.ipoc == "4"


def test_parse_sen_refuses_a_dtd() -> None:
    with pytest.raises(ProtocolError, match="DTD refused"):
        parse_sen(b'<!DOCTYPE Sen [<!ENTITY x "y">]><Sen><IPOC>1</IPOC></Sen>')


finite = st.floats(allow_nan=False, allow_infinity=False)
poses = st.builds(CartesianPose, finite, finite, finite, finite, finite, finite)


@settings(max_examples=300, deadline=None)
@given(rkorr=poses, ipoc=st.integers(min_value=0, max_value=2**64), stop=st.none() | st.booleans())
def test_any_finite_correction_round_trips_to_four_decimals(
    rkorr: CartesianPose, ipoc: int, stop: bool | None
) -> None:
    # Any finite double, however large: 6 values of up to ~310 digits stay under 8 KiB.
    back = parse_sen(build_sen(SensorAnswer(str(ipoc), rkorr, stop=stop), "ImFree"))
    assert back.ipoc == str(ipoc) and back.stop is stop
    for sent, got in zip(rkorr.as_tuple(), back.rkorr.as_tuple(), strict=True):
        assert got == float(f"{sent:.4f}")
        assert abs(got - sent) <= 0.5e-4 + abs(sent) * 1e-15


@settings(max_examples=300, deadline=None)
@given(data=st.binary(max_size=600))
def test_arbitrary_bytes_raise_only_protocol_error(data: bytes) -> None:
    with contextlib.suppress(ProtocolError):
        parse_sen(data)
