"""Fuzzing ServiceCore.on_datagram (bounded, in CI): arbitrary bytes and mutated real packets.

Whatever comes in, on_datagram never raises; an answer, when there is one, is a well-formed
<Sen> that the robot's parser reads, with finite values within v_max·τ / w_max·τ, echoing the
IPOC of the packet (or the IPOC the bytes still show). The core is tracking (a hole pose is
held) and has seen good packets before, so a mutation reaches the servo and the supervisor,
not just the parser. The unbounded search is fuzz/fuzz_rob.py (atheris).
"""

from __future__ import annotations

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fvs_rsi.pose import abc_to_matrix, rotation_angle_deg
from fvs_rsi.protocol.messages import CartesianPose, RobotFrame
from fvs_rsi.protocol.rob import build_rob
from fvs_rsi.protocol.sen import parse_sen
from fvs_rsi.protocol.xml_read import scan_ipoc
from fvs_rsi.service.bundled import demo_settings
from fvs_rsi.service.core import ServiceCore
from sim import paper_scenario

SETTINGS = demo_settings()
TAU = SETTINGS.control.cycle_s
MAX_MM = SETTINGS.control.v_max * TAU * 1e3
MAX_DEG = SETTINGS.control.w_max * TAU
WARM_UP = 20  # good packets before the fuzzed one: the servo is moving
START = paper_scenario.FLANGE_START_MM_DEG


def packet(ipoc: int, pose: tuple[float, ...] = START, delay: int = 0) -> bytes:
    return build_rob(RobotFrame(ipoc=str(ipoc), rist=CartesianPose(*pose), delay=delay))


def tracking_core() -> ServiceCore:
    core = ServiceCore(SETTINGS)
    core.hold_hole(paper_scenario.hole_in_base())
    for k in range(WARM_UP):
        core.on_datagram(packet(1_000_000 + 4 * k), k * TAU)
    assert core.state.value == "tracking"
    return core


NEXT = packet(1_000_000 + 4 * WARM_UP)


def check_answer(core: ServiceCore, data: bytes) -> None:
    reply = core.on_datagram(data, WARM_UP * TAU)
    if reply is None:
        assert scan_ipoc(data) is None  # only a datagram without a readable IPOC goes unanswered
        return
    answer = parse_sen(reply.payload)
    k = answer.rkorr
    values = k.as_tuple()
    assert all(math.isfinite(v) for v in values)
    assert math.hypot(k.x_mm, k.y_mm, k.z_mm) <= MAX_MM + 1e-9
    assert rotation_angle_deg(abc_to_matrix(k.a_deg, k.b_deg, k.c_deg)) <= MAX_DEG + 1e-9
    assert answer.sen_type == SETTINGS.rsi.sentype
    assert answer.ipoc, "an answer always echoes an IPOC"


fuzz = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@fuzz
@given(st.binary(max_size=2000))
def test_arbitrary_bytes(data: bytes) -> None:
    check_answer(tracking_core(), data)


splice_text = st.text(alphabet="<>/=\"'&;!? \r\nRobIPOCRIstXYZABCDelay0123456789.-+eEnaif_")


@fuzz
@given(
    start=st.integers(min_value=0, max_value=len(NEXT)),
    length=st.integers(min_value=0, max_value=40),
    junk=st.binary(max_size=40) | splice_text.map(str.encode),
)
def test_mutated_packets(start: int, length: int, junk: bytes) -> None:
    check_answer(tracking_core(), NEXT[:start] + junk + NEXT[start + length :])


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
wild = finite | st.sampled_from([1e308, -1e308, 5e-324, 0.0, -0.0, 1e17, 359.9999, -720.0])


@fuzz
@given(
    pose=st.tuples(wild, wild, wild, wild, wild, wild),
    ipoc=st.integers(min_value=0, max_value=10**20),
    delay=st.integers(min_value=-(2**40), max_value=2**40),
)
def test_wild_but_well_formed_values(pose: tuple[float, ...], ipoc: int, delay: int) -> None:
    """Numbers the parser accepts (finite) but no robot sends: a TCP at 1e308 mm, angles far
    out of range, an IPOC of 20 digits, a negative Delay. The math behind them must not blow
    up into a non-finite or oversized answer."""
    attrs = " ".join(f'{name}="{value!r}"' for name, value in zip("XYZABC", pose, strict=True))
    text = f'<Rob Type="KUKA"><RIst {attrs}/><Delay D="{delay}"/><IPOC>{ipoc}</IPOC></Rob>'
    check_answer(tracking_core(), text.encode())
