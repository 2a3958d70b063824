"""parse_rob's match for the compact packet against the full parser (lxml and the element walk,
the spec): the same RobotFrame, or the same ProtocolError, for every packet, canonical or not."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi.protocol.errors import ProtocolError
from fvs_rsi.protocol.messages import CartesianPose, RobotFrame
from fvs_rsi.protocol.rob import _frame, build_rob, parse_rob, parse_rob_cycle
from fvs_rsi.protocol.rob_scan import scan_rob
from fvs_rsi.protocol.xml_read import ambiguous_ipoc, ipoc_candidates, read_datagram

MAX = 8192
values = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e17, max_value=1e17)
six = st.tuples(*[values] * 6)
names = st.text(alphabet='AKUaku09_-.:IPOC<&" é', max_size=40)


def full_parser(data: bytes) -> RobotFrame:
    """parse_rob without the match: the full parser alone."""
    if len(data) <= MAX and ambiguous_ipoc(data):
        raise ProtocolError("ambiguous IPOC", candidates=ipoc_candidates(data))
    return read_datagram(data, MAX, _frame)


def outcome(parse, data: bytes) -> object:
    try:
        return parse(data)
    except ProtocolError as err:
        return ("error", str(err), err.ipoc, err.candidates)


@st.composite
def packets(draw) -> bytes:
    pose = st.none() | six.map(lambda v: CartesianPose(*v))
    frame = RobotFrame(
        ipoc=draw(st.from_regex(r"\A[0-9]{1,34}\Z")),
        rob_type=draw(st.sampled_from(["KUKA", "", "kuka_1"]) | names),
        rist=draw(pose),
        rsol=draw(pose),
        aipos=draw(st.none() | six),
        asipos=draw(st.none() | six),
        eipos=draw(st.none() | six),
        espos=draw(st.none() | six),
        delay=draw(st.none() | st.integers(0, 10**12)),
        extra=draw(st.sampled_from([{}, {}, {"DiL": "0"}, {"Digout": {"o1": "1"}}])),
    )
    return build_rob(frame, draw(st.integers(0, 8)))


def cycle_of_frame(data: bytes) -> tuple[str, tuple[float, ...] | None, int | None]:
    """What the service reads of a packet, taken from the full RobotFrame."""
    frame = parse_rob(data)
    return frame.ipoc, None if frame.rist is None else frame.rist.as_tuple(), frame.delay


@settings(max_examples=1000, deadline=None)
@given(packets())
def test_built_packets_read_as_the_full_parser_reads_them(data: bytes) -> None:
    assert outcome(parse_rob, data) == outcome(full_parser, data)
    # parse_rob_cycle (the service's reading, no RobotFrame) reads the same, or refuses alike.
    assert outcome(parse_rob_cycle, data) == outcome(cycle_of_frame, data)


@settings(max_examples=1000, deadline=None)
@given(
    packets(),
    st.integers(0, 400),
    st.integers(0, 12),
    st.binary(max_size=12)
    | st.text(alphabet="<>/=\"' \r\n\tRobIPOCDelayRIst0123456789.-+eE_").map(str.encode),
)
def test_mutated_packets_read_as_the_full_parser_reads_them(
    data: bytes, start: int, length: int, junk: bytes
) -> None:
    mutated = data[:start] + junk + data[start + length :]
    assert outcome(parse_rob, mutated) == outcome(full_parser, mutated)
    assert outcome(parse_rob_cycle, mutated) == outcome(cycle_of_frame, mutated)


def test_the_compact_packet_takes_the_match() -> None:
    frame = RobotFrame(
        ipoc="4",
        rist=CartesianPose(1.0, -2.0, 3.5, 0.0, 90.0, -180.0),
        aipos=(0.0, -90.0, 90.0, 0.0, 45.0, 0.0),
        delay=3,
    )
    data = build_rob(frame)
    assert scan_rob(data) is not None
    assert parse_rob(data) == full_parser(data) == frame
    assert parse_rob_cycle(data) == ("4", (1.0, -2.0, 3.5, 0.0, 90.0, -180.0), 3)
    # Too large for the service's limit: refused as the full parser refuses it.
    assert outcome(lambda d: parse_rob_cycle(d, 64), data) == outcome(
        lambda d: read_datagram(d, 64, _frame), data
    )
