"""The service core as a pure closed loop: packets in, answers out, the robot moved by them."""

import itertools
import math

import numpy as np
import pytest

from fvs_rsi.config import PoscorrLimits, Settings
from fvs_rsi.control.rkorr import apply_relative_correction
from fvs_rsi.pose import (
    angle_between_deg,
    invert,
    pose_to_matrix,
    rotation_angle_deg,
)
from fvs_rsi.protocol.messages import CartesianPose
from fvs_rsi.protocol.sen import parse_sen
from fvs_rsi.service.core import ServiceCore
from sim import paper_scenario
from tests.helpers import CYCLE_S, MOUNT, seen
from tests.helpers import paper_settings as settings
from tests.helpers import rob_packet as packet

WIRE_M = 0.5e-6  # what the wire's 4-decimal resolution can add to a camera step


def apply(t: np.ndarray, korr: CartesianPose, frame: str) -> np.ndarray:
    return apply_relative_correction(
        t,
        (korr.x_mm * 1e-3, korr.y_mm * 1e-3, korr.z_mm * 1e-3),
        (korr.a_deg, korr.b_deg, korr.c_deg),
        frame,
    )


def run_loop(core: ServiceCore, cycles: int, frame: str = "base", camera_every: int = 8, blind=()):
    """The robot follows every answer exactly; the camera sees the truth every 8th cycle
    (31 Hz) with a 2-cycle latency, except in the cycles listed in ``blind``."""
    t = paper_scenario.flange_start_matrix()
    history = {}
    steps = []
    for k in range(cycles):
        now = k * CYCLE_S
        history[k] = t
        if k % camera_every == 0 and k >= 2 and k not in blind:
            core.on_observation((k - 2) * CYCLE_S, True, seen(history[k - 2]), 0.95)
        reply = core.on_datagram(packet(1000 + 4 * k, t), now)
        answer = parse_sen(reply.payload)
        assert answer.ipoc == str(1000 + 4 * k)
        t_next = apply(t, answer.rkorr, frame)
        rel = invert(t @ MOUNT) @ (t_next @ MOUNT)
        tcp_m = np.linalg.norm(t_next[:3, 3] - t[:3, 3])
        steps.append((np.linalg.norm(rel[:3, 3]), rotation_angle_deg(rel[:3, :3]), answer, tcp_m))
        t = t_next
    return t, steps


def goal_errors(t_base_tcp: np.ndarray, s: Settings) -> tuple[float, float]:
    t_cam_d = seen(t_base_tcp) @ invert(
        pose_to_matrix(s.target.x, s.target.y, s.target.z, 0, s.target.b, s.target.c)
    )
    return float(np.linalg.norm(t_cam_d[:3, 3])) * 1e3, angle_between_deg(t_cam_d[:3, 2], (0, 0, 1))


@pytest.mark.parametrize("frame", ["base", "tool"])
def test_closed_loop_reaches_the_goal_within_the_limits(frame: str) -> None:
    s = settings(rsi={"correction_frame": frame})
    core = ServiceCore(s)
    t, steps = run_loop(core, int(40 / CYCLE_S), frame)
    pos_mm, axis_deg = goal_errors(t, s)
    # The paper's criterion, reached at ~24 s on ideal measurements. The tail's steps are far
    # below the wire's 4 decimals by then: they must not be lost to its rounding.
    assert pos_mm < 1.0 and axis_deg < 0.1
    max_mm = max(st[0] for st in steps) * 1e3
    max_deg = max(st[1] for st in steps)
    assert max_mm <= 0.2 + 1e-9 and max_deg <= 0.16 + 1e-9
    # The flange too: the 80 mm mount swings it further than the camera when both turn.
    assert max(st[3] for st in steps) * 1e3 <= 0.2 + 1e-9
    assert max(max(st[0], st[3]) for st in steps) * 1e3 > 0.199  # it did run at the cap
    assert core.counters.vetoed == 0


def test_start_is_a_ramp_not_a_jump() -> None:
    core = ServiceCore(settings())
    _, steps = run_loop(core, 60)
    sizes = [st[0] for st in steps]
    dv = 0.5 * CYCLE_S**2  # [safety] decel · τ²
    # The wire's 4 decimals (0.1 µm, 1e-4° through the 80 mm mount) move a step by < 0.5 µm.
    assert all(b - a <= dv + WIRE_M for a, b in itertools.pairwise(sizes))
    assert sizes[0] == 0.0  # no pose before the first frame
    assert max(max(st[0], st[3]) for st in steps) > 0.199e-3


def test_losing_the_camera_ramps_down_and_resumes() -> None:
    core = ServiceCore(settings())
    blind = set(range(500, 900))  # 1.6 s without frames, while running at v_max
    _, steps = run_loop(core, 1300, blind=blind)
    sizes = np.array([st[0] for st in steps])
    states = [st[2] for st in steps]
    fastest = np.array([max(st[0], st[3]) for st in steps])
    assert fastest[490] > 1.99e-4
    # 0.2 s max_age after the last frame, then a ramp of v/decel = 0.1 s: zero by ~cycle 580.
    assert np.all(sizes[600:900] == 0.0)
    assert sizes[540] > 0.0  # ... and not an instant stop either
    dv = 0.5 * CYCLE_S**2
    assert np.all(np.abs(np.diff(sizes[490:600])) <= dv + WIRE_M)
    assert fastest[1200] > 1.99e-4  # back at full speed
    assert all(not a.stop for a in states)


def test_envelope_stop_sends_stop_and_a_message() -> None:
    box = PoscorrLimits(lower_m=(-0.01, -0.01, -0.01), upper_m=(0.01, 0.01, 0.01), max_rot_deg=45)
    s = settings(rsi={"poscorr": box})
    core = ServiceCore(s)
    t, steps = run_loop(core, 400)
    stops = [st[2] for st in steps if st[2].stop]
    assert stops and all(a.rkorr == CartesianPose(0, 0, 0, 0, 0, 0) for a in stops)
    assert "POSCORR" in (stops[0].estr or "")
    assert core.counters.envelope_stops == 1
    # BASE corrections: the accumulated correction is the TCP's displacement, kept in the box.
    assert np.all(np.abs(t[:3, 3] - paper_scenario.flange_start_matrix()[:3, 3]) <= 0.01 + 1e-9)


def test_duplicate_stale_and_malformed_packets_are_not_new_steps() -> None:
    core = ServiceCore(settings())
    t = paper_scenario.flange_start_matrix()
    for k in range(100):
        core.on_observation(k * CYCLE_S, True, seen(t), 0.95)
        core.on_datagram(packet(4 + 4 * k, t), k * CYCLE_S)  # IPOC 0 is no robot cycle
    moving = parse_sen(core.on_datagram(packet(404, t), 0.4).payload)
    assert moving.rkorr != CartesianPose(0, 0, 0, 0, 0, 0)
    dup = parse_sen(core.on_datagram(packet(404, t), 0.4001).payload)
    stale = parse_sen(core.on_datagram(packet(400, t), 0.4002).payload)
    for a in (dup, stale):
        assert a.rkorr == CartesianPose(0, 0, 0, 0, 0, 0)
    assert dup.ipoc == "404" and stale.ipoc == "400"
    bad = core.on_datagram(
        b'<Rob Type="KUKA"><RIst X="nan" Y="0" Z="0" A="0" B="0" C="0"/><IPOC>408</IPOC></Rob>',
        0.404,
    )
    # The robot's own next cycle, unreadable: not a jump to zero but the first cycle of a
    # ramp-down on the last plausible pose (issue #13).
    ramp = parse_sen(bad.payload)
    assert ramp.ipoc == "408" and not ramp.stop
    assert 0.0 < math.hypot(*ramp.rkorr.as_tuple()[:3]) <= math.hypot(*moving.rkorr.as_tuple()[:3])
    assert core.on_datagram(b"<Rob><RIst/></Rob>", 0.405) is None
    assert core.counters.unanswerable == 1
    assert core.session.duplicates == 1 and core.session.stale == 1


def test_ipoc_only_first_packet_is_answered_with_zero() -> None:
    core = ServiceCore(settings())
    a = parse_sen(
        core.on_datagram(b'<Rob Type="KUKA"><IPOC>123456789012</IPOC></Rob>', 0.0).payload
    )
    assert a.ipoc == "123456789012" and a.rkorr == CartesianPose(0, 0, 0, 0, 0, 0)


def test_silence_starts_a_new_session_from_rest() -> None:
    core = ServiceCore(settings())
    run_loop(core, 500)
    t = paper_scenario.flange_start_matrix()
    a = parse_sen(core.on_datagram(packet(10**9, t), 500 * CYCLE_S + 1.0).payload)
    assert core.counters.sessions == 2
    # After the gap the pose is stale anyway, and the motion restarts from zero.
    assert math.hypot(a.rkorr.x_mm, a.rkorr.y_mm, a.rkorr.z_mm) == 0.0
