"""Motion safety in the pure core (issue #13): whatever arrives, the robot's step changes by at
most decel·τ² a cycle (plus wire rounding), and stops brake before Stop = 1."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given
from hypothesis import settings as hsettings
from hypothesis import strategies as st

from fvs_rsi.pose import make_transform
from fvs_rsi.service.core import ServiceCore
from tests.helpers import paper_settings as settings
from tests.service.motion_loop import HOLE, Loop, rist_packet

TRACKING_K = 150  # by then the approach runs at v_max·τ (0.2 mm a cycle)


def test_fault_free_approach_is_smooth() -> None:
    loop = Loop(settings())
    loop.run(400)
    loop.assert_smooth()
    assert loop.speed_mm(TRACKING_K) > 0.15


def test_rist_jump_holds_the_last_plausible_pose_and_ramps_down() -> None:
    for override in ({"x_mm": 1e6}, {"y_mm": 1e308}, {"z_mm": -1e308}):

        def packets(k: int, ipoc: int, t: np.ndarray, o: dict = override) -> list[bytes]:
            return [rist_packet(ipoc, t, **(o if 200 <= k < 260 else {}))]

        loop = Loop(settings(), packets=packets)
        loop.run(400)
        loop.assert_smooth()
        assert loop.core.counters.implausible_rist == 60, override
        assert loop.speed_mm(258) == 0.0  # ramped to rest, holding on the last plausible pose
        assert loop.speed_mm(399) > 0.15  # and back to tracking after


def test_a_second_hole_is_approached_from_rest_never_reversed_at_speed() -> None:
    second = make_transform(np.eye(3), (0.0, -0.08, 0.05)) @ HOLE

    def hole(k: int) -> np.ndarray:
        return second if k >= 200 else HOLE

    loop = Loop(settings(), hole=hole)
    loop.run(600)
    loop.assert_smooth()
    assert loop.core.counters.new_holes == 1
    speeds = [loop.speed_mm(k) for k in range(200, 600)]
    assert min(speeds) == 0.0 and speeds[-1] > 0.1
    # From the jump on, the step points towards the new hole only after a stop: every non-zero
    # step before the stop continues the old direction.
    old = loop.steps[199][:3]
    first_rest = 200 + speeds.index(0.0)
    for k in range(200, first_rest):
        assert float(loop.steps[k][:3] @ old) > 0.0


def test_sigterm_mid_tracking_brakes_then_sends_stop() -> None:
    def before(k: int, core: ServiceCore) -> None:
        if k == 200:
            core.request_stop("fvs-rsi shutting down")

    loop = Loop(settings(safety={"stop_cycles": 5}), before=before)
    loop.run(260)
    loop.assert_smooth()
    stops = [i for i, a in enumerate(loop.answers) if a.stop]
    assert stops, "no Stop = 1 was sent"
    braking = loop.answers[200 : stops[0]]
    assert len(braking) >= 20  # 0.2 mm at 8 µm a cycle: 25 cycles of braking
    assert all(not any(loop.answers[i].rkorr.as_tuple()) for i in stops)
    assert loop.speed_mm(stops[0] - 1) == 0.0  # at rest before the first Stop = 1
    assert loop.core.counters.hard_stops == 0


def test_envelope_stop_reserves_the_braking_distance() -> None:
    limit_m = 0.012
    s = settings()
    s = s.model_copy(
        update={
            "rsi": s.rsi.model_copy(
                update={
                    "poscorr": s.rsi.poscorr.model_copy(
                        update={"lower_m": (-limit_m,) * 3, "upper_m": (limit_m,) * 3}
                    )
                }
            )
        }
    )
    loop = Loop(s)
    end = loop.run(400)
    loop.assert_smooth()
    c = loop.core.counters
    assert c.envelope_stops == 1 and c.hard_stops == 0
    moved = end[:3, 3] - loop.poses[0][:3, 3]
    assert np.all(np.abs(moved) <= limit_m + 1e-6), moved
    stops = [i for i, a in enumerate(loop.answers) if a.stop]
    assert stops and loop.speed_mm(stops[0] - 1) == 0.0


def test_a_hard_fault_stops_at_once_and_is_counted() -> None:
    def before(k: int, core: ServiceCore) -> None:
        if k == 200:
            core.request_stop("internal fault: test", hard=True)

    loop = Loop(settings(), before=before)
    loop.run(210)
    assert loop.answers[200].stop and loop.core.counters.hard_stops == 1


# -- the property: any sequence of packets and observations keeps the bound -----------------

_EVENTS = st.sampled_from(
    ["ok"] * 6 + ["jump", "huge", "lost", "duplicate", "no_rist", "junk", "hole", "stop"]
)


@hsettings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(st.tuples(st.integers(0, 249), _EVENTS), max_size=12),
    st.floats(-0.1, 0.1),
)
def test_any_sequence_keeps_the_step_change_bound(events, hole_shift_m) -> None:
    at = {k: e for k, e in events}
    holes = {k for k, e in events if e == "hole"}

    def packets(k: int, ipoc: int, t: np.ndarray) -> list[bytes]:
        e = at.get(k, "ok")
        if e == "jump":
            return [rist_packet(ipoc, t, x_mm=1e6)]
        if e == "huge":
            return [rist_packet(ipoc, t, y_mm=-1e308, a_deg=1e308)]
        if e == "lost":
            return []
        if e == "duplicate":
            return [rist_packet(ipoc, t)] * 2
        if e == "no_rist":
            return [f"<Rob><IPOC>{ipoc}</IPOC></Rob>".encode()]
        if e == "junk":
            return [b"<Rob><IPOC>1</IPOC><IPOC>2</IPOC></Rob>", rist_packet(ipoc, t)]
        return [rist_packet(ipoc, t)]

    def hole(k: int) -> np.ndarray:
        shifted = sum(1 for h in holes if h <= k)
        return make_transform(np.eye(3), (0.0, hole_shift_m * shifted, 0.0)) @ HOLE

    def before(k: int, core: ServiceCore) -> None:
        if at.get(k) == "stop":
            core.request_stop("stop")

    loop = Loop(settings(), packets=packets, hole=hole, before=before)
    loop.run(300)
    loop.assert_smooth()


# -- the IPOC from exactly one place ------------------------------------------------------------

RIST_XML = b'<RIst X="1400" Y="0" Z="1200" A="0" B="90" C="0"/>'


def malformed_variants(ipoc: int) -> list[bytes]:
    """Datagrams from the robot's own source that must not be taken as a cycle of its own (the
    IPOC in a comment, in CDATA, nested, twice, or not plain digits), plus one far ahead."""
    own, other = str(ipoc).encode(), str(ipoc + 400).encode()
    return [
        b"<Rob>"
        + RIST_XML
        + b"<!-- <IPOC>"
        + other
        + b"</IPOC> --><IPOC>"
        + own
        + b"</IPOC></Rob>",
        b"<Rob>" + RIST_XML + b"<IPOC><![CDATA[" + own + b"]]></IPOC></Rob>",
        b"<Rob>"
        + RIST_XML
        + b"<DiL><IPOC>"
        + other
        + b"</IPOC></DiL><IPOC>"
        + own
        + b"</IPOC></Rob>",
        b"<Rob>" + RIST_XML + b"<IPOC>" + other + b"</IPOC><IPOC>" + own + b"</IPOC></Rob>",
        b"<Rob>" + RIST_XML + b"<IPOC>0</IPOC></Rob>",
        b"<Rob>" + RIST_XML + b"<IPOC>-5</IPOC></Rob>",
        b"<Rob>" + RIST_XML + b"<IPOC>+" + own + b"</IPOC></Rob>",
        b"<Rob>" + RIST_XML + b"<IPOC>" + own + b".0</IPOC></Rob>",
        b"<Rob>" + RIST_XML + b"<IPOC>" + str(ipoc + 1600).encode() + b"</IPOC></Rob>",
    ]


def test_malformed_ipocs_start_nothing_and_stall_nothing() -> None:
    echoed: list[str] = []

    def packets(k: int, ipoc: int, t: np.ndarray) -> list[bytes]:
        real = rist_packet(ipoc, t)
        if 200 <= k < 209:
            return [malformed_variants(ipoc)[k - 200], real]
        return [real]

    loop = Loop(settings(), packets=packets)
    original = loop.core.on_datagram

    def spy(data: bytes, now_s: float):
        reply = original(data, now_s)
        if reply is not None and b'RIst X="1400"' in data:
            from fvs_rsi.protocol.sen import parse_sen

            echoed.append(parse_sen(reply.payload).ipoc)
        return reply

    loop.core.on_datagram = spy  # type: ignore[method-assign]
    loop.run(300)
    loop.assert_smooth()
    # Not one of the foreign IPOCs was echoed; the robot's own ambiguous packets were answered
    # with its own IPOC (ramping on the last plausible pose), the rest not at all or with the
    # far-ahead IPOC itself (a jump: zero, counted, nothing stalled).
    assert set(echoed) <= {str(1000 + 4 * k) for k in range(200, 209)} | {
        str(1000 + 4 * 208 + 1600)
    }
    assert all(loop.applied[200:300])  # the robot got its answer in every cycle
    assert loop.core.session.jumps == 1 and loop.core.session.stale == 0
    assert loop.speed_mm(299) > 0.15


def test_a_first_ipoc_far_ahead_costs_one_cycle_not_a_hundred() -> None:
    def packets(k: int, ipoc: int, t: np.ndarray) -> list[bytes]:
        if k == 0:
            return [rist_packet(ipoc + 1600, t), rist_packet(ipoc, t)]
        return [rist_packet(ipoc, t)]

    loop = Loop(settings(), packets=packets)
    loop.run(200)
    loop.assert_smooth()
    s = loop.core.session
    assert s.stale == 0 and s.jumps == 1 and s.restarts == 1
    assert all(loop.applied[1:])  # cycle 0 answered zero (a jump), from cycle 1 on as always
    assert loop.speed_mm(199) > 0.0
