"""The insertion task in the pure core (issue #16), closed over the robot's kinematics: the
robot applies every answer, the camera sees the truth every 8th cycle unless it is nearer than
0.3 m (the D435's minimum range) or out. What is judged is the truth (the robot's poses, the
true hole), not the service's belief."""

from __future__ import annotations

import numpy as np

from fvs_rsi.config import PoscorrLimits, Settings
from fvs_rsi.control.insertion import Phase
from fvs_rsi.control.insertion_geometry import tip_in_hole
from fvs_rsi.pose import invert, make_transform
from fvs_rsi.protocol.messages import RobotFrame
from fvs_rsi.protocol.rob import build_rob
from fvs_rsi.service.core import ServiceCore
from sim import paper_scenario
from tests.helpers import paper_settings
from tests.service.motion_loop import CYCLE_S, HOLE, MOUNT, Loop, rist_packet

WIDE = PoscorrLimits(lower_m=(-1.2, -1.2, -1.2), upper_m=(1.2, 1.2, 1.2))
MIN_RANGE_M = 0.3


def _settings(**insertion: object) -> Settings:
    return paper_settings(
        control={"beta_p": 0.01, "beta_r": 0.01},
        insertion={"enabled": True, "speed_m_s": 0.045, **insertion},
        rsi={"poscorr": WIDE},
    )


def _in_range(k: int, seen: np.ndarray) -> bool:
    return bool(seen[2, 3] > MIN_RANGE_M)


def _truth(loop: Loop, hole: np.ndarray = HOLE) -> np.ndarray:
    """(lateral_mm, axis_deg, depth_m) of the true tip in the true hole frame, per cycle."""
    tool = loop.settings.insertion.tool_matrix()
    rows = [tip_in_hole(invert(t @ MOUNT) @ hole, tool) for t in loop.poses]
    return np.array([(lat * 1e3, ax, d) for lat, ax, d in rows])


def _entry_lateral_mm(truth: np.ndarray) -> float:
    k = int(np.argmax(truth[:, 2] >= 0.0))
    assert truth[k, 2] >= 0.0 > truth[k - 1, 2]
    return float(truth[k, 0])


def test_the_whole_task_inserts_on_the_axis_and_stops_after_retract() -> None:
    loop = Loop(_settings(), visible=_in_range)
    loop.run(round(45.0 / CYCLE_S))
    hook = loop.core.insertion
    assert hook is not None and hook.phase is Phase.DONE and hook.machine.reason is None
    truth = _truth(loop)
    assert _entry_lateral_mm(truth) <= 1.0
    inside = truth[:, 2] > -0.01
    assert truth[inside, 0].max() <= 1.0 and truth[inside, 1].max() <= 0.3
    assert truth[:, 2].max() >= 0.05 - 0.001  # the depth, past the wall surface
    assert hook.max_blind_m > 0.3  # the last 0.35 m in and out were blind
    loop.assert_smooth()  # every step within v_max·τ, every change within decel·τ²
    texts = [a.estr for a in loop.answers]
    for phase in ("approach", "aligned", "insert", "dwell", "retract"):
        assert f"insertion {phase}" in texts
    stops = [k for k, a in enumerate(loop.answers) if a.stop]
    assert stops and loop.answers[stops[0]].estr == "insertion done"
    assert truth[stops[0], 2] < -0.59  # back at the standoff before Stop = 1
    summary = hook.summary(45.0)
    assert summary["result"] == "inserted" and summary["reason"] is None


def test_close_frames_biased_sideways_do_not_steer_the_entry() -> None:
    # Nearer than 0.45 m the camera sees the hole 0.8 mm off its axis (under max_jump_m and
    # max_lateral_mm: a D435's close-range error), then from 0.3 m nothing. The hole locked at
    # the standoff steers the tool in; the close frames only check it.
    biased = HOLE @ make_transform(np.eye(3), (0.0008, 0.0, 0.0))
    loops: list[Loop] = []

    def hole(k: int) -> np.ndarray:
        cam = loops[0].poses[-1] @ MOUNT
        return biased if (invert(cam) @ HOLE)[2, 3] < 0.45 else HOLE

    loop = Loop(_settings(), visible=_in_range, hole=hole)
    loops.append(loop)
    loop.run(round(45.0 / CYCLE_S))
    hook = loop.core.insertion
    assert hook is not None and hook.phase is Phase.DONE and hook.machine.reason is None
    assert _entry_lateral_mm(_truth(loop)) <= 0.2
    loop.assert_smooth()


def test_a_noisy_camera_is_locked_on_enough_of_its_frames_not_of_their_running_mean() -> None:
    # Every frame sees the hole with 0.6 mm of noise across its axis (the realistic D435:
    # 0.25 / 0.57 mm): the fusion's running mean of 3 scatters by only 0.27 mm. The lock undoes
    # it and waits for the frames' own scatter over √n to come within lock_error_mm (0.15 mm):
    # 16 frames here (seed 4); on the running mean's scatter it locked on its first 10.
    rng = np.random.default_rng(4)

    def hole(k: int) -> np.ndarray:
        return HOLE @ make_transform(np.eye(3), (*rng.normal(0.0, 0.0006, 2), 0.0))

    loop = Loop(_settings(), visible=_in_range, hole=hole)
    loop.run(round(55.0 / CYCLE_S))
    hook = loop.core.insertion
    assert hook is not None and hook.phase is Phase.DONE and hook.machine.reason is None
    summary = hook.summary(55.0)
    assert summary["result"] == "inserted" and summary["lock_frames"] >= 14
    assert _entry_lateral_mm(_truth(loop)) <= 3 * 0.15
    loop.assert_smooth()


def test_a_path_outside_the_envelope_never_starts() -> None:
    s = _settings().model_copy(update={"rsi": paper_settings().rsi})  # POSCORR ±0.5 m
    loop = Loop(s, visible=_in_range)
    loop.run(round(14.0 / CYCLE_S))
    hook = loop.core.insertion
    assert hook is not None and hook.phase is Phase.DONE and not hook.machine.started
    assert hook.machine.reason == "planned insertion path leaves the POSCORR envelope"
    assert _truth(loop)[:, 2].max() < -0.59
    assert loop.answers[-1].stop and loop.answers[-1].estr.startswith("insertion aborted")
    assert hook.summary(14.0)["result"] == "aborted"


def test_a_lateral_error_during_insertion_aborts_and_retracts() -> None:
    moved = HOLE @ make_transform(np.eye(3), (0.003, 0.0, 0.0))  # 3 mm sideways at 14 s
    loop = Loop(_settings(), visible=_in_range, hole=lambda k: HOLE if k < 3500 else moved)
    loop.run(round(40.0 / CYCLE_S))
    hook = loop.core.insertion
    assert hook is not None and hook.phase is Phase.DONE
    assert hook.machine.reason is not None and hook.machine.reason.startswith("lateral error")
    truth = _truth(loop, moved)
    assert truth[:, 2].max() < 0.0  # it never reached the wall
    assert truth[-1, 2] < -0.59 and loop.answers[-1].stop
    loop.assert_smooth()


def test_blind_travel_past_blind_max_m_aborts() -> None:
    loop = Loop(_settings(blind_max_m=0.1), visible=_in_range)
    loop.run(round(40.0 / CYCLE_S))
    hook = loop.core.insertion
    assert hook is not None and hook.phase is Phase.DONE
    assert hook.machine.reason is not None and hook.machine.reason.startswith("vision lost")
    assert _truth(loop)[:, 2].max() < -0.15  # 0.3 m seen + 0.1 m blind + braking
    loop.assert_smooth()


def test_a_two_second_vision_outage_while_inserting_is_ridden_out_blind() -> None:
    outage = range(round(13.0 / CYCLE_S), round(15.0 / CYCLE_S))
    loop = Loop(_settings(), visible=lambda k, seen: k not in outage and _in_range(k, seen))
    loop.run(round(45.0 / CYCLE_S))
    hook = loop.core.insertion
    assert hook is not None and hook.phase is Phase.DONE and hook.machine.reason is None
    assert _entry_lateral_mm(_truth(loop)) <= 1.0
    loop.assert_smooth()


def test_a_hole_estimate_that_jumps_while_inserting_aborts_and_retracts_along_the_old_one() -> None:
    jumped = HOLE @ make_transform(np.eye(3), (0.03, 0.0, 0.0))  # 30 mm > max_jump_m, at 16 s
    loop = Loop(_settings(), visible=_in_range, hole=lambda k: HOLE if k < 4000 else jumped)
    loop.run(round(45.0 / CYCLE_S))
    hook = loop.core.insertion
    assert hook is not None and hook.phase is Phase.DONE
    assert hook.machine.reason == "hole estimate jumped"
    truth = _truth(loop)  # against the hole it went towards: it never left its axis
    assert truth[:, 0][truth[:, 2] > -0.5].max() <= 1.0
    assert truth[-1, 2] < -0.59 and loop.answers[-1].stop
    loop.assert_smooth()


def _gap(start_s: float, gap_s: float = 0.6):
    """The robot's packets stop for ``gap_s`` (longer than SESSION_GAP_S: a new RSI session)."""
    lost = range(round(start_s / CYCLE_S), round((start_s + gap_s) / CYCLE_S))
    return lambda k, ipoc, t: [] if k in lost else [rist_packet(ipoc, t)]


def test_a_new_rsi_session_mid_insertion_aborts_and_retracts() -> None:
    loop = Loop(_settings(), visible=_in_range, packets=_gap(16.0))
    loop.run(round(45.0 / CYCLE_S))
    hook = loop.core.insertion
    assert hook is not None and hook.phase is Phase.DONE
    assert hook.machine.reason == "RSI session restarted mid-insertion"
    assert loop.core.counters.sessions == 2
    truth = _truth(loop)
    k_gap = round(16.0 / CYCLE_S)
    assert truth[k_gap, 2] > -0.59  # it was on its way in when the session ended
    assert truth[-1, 2] < -0.59 and loop.answers[-1].stop  # out again before Stop = 1
    assert loop.answers[-1].estr == "insertion aborted: RSI session restarted mid-insertion"
    loop.assert_smooth()


def test_a_new_session_after_a_finished_task_begins_a_new_one() -> None:
    first: list[Phase] = []

    def note(k: int, core: ServiceCore) -> None:
        if k == round(41.9 / CYCLE_S) and core.insertion is not None:
            first.append(core.insertion.phase)

    loop = Loop(_settings(), visible=_in_range, packets=_gap(42.0), before=note)
    loop.run(round(45.0 / CYCLE_S))
    hook = loop.core.insertion
    assert first == [Phase.DONE]  # the first task was over before the gap
    assert hook is not None and not hook.machine.aborted
    assert min(hook.machine.entered_s.values()) >= 42.6  # a new task, from approach
    assert hook.machine.entered_s[Phase.APPROACH] >= 42.6
    assert not loop.answers[-1].stop
    loop.assert_smooth()


def test_a_task_a_hard_fault_ended_in_the_hole_stays_stopped_in_the_next_session() -> None:
    def fault(k: int, core: ServiceCore) -> None:
        if k == round(16.0 / CYCLE_S):
            core.request_stop("test fault", hard=True)

    loop = Loop(_settings(), visible=_in_range, packets=_gap(17.0), before=fault)
    loop.run(round(20.0 / CYCLE_S))
    hook = loop.core.insertion
    assert hook is not None and hook.phase is Phase.DONE and hook.machine.started
    assert loop.core.counters.sessions == 2
    after = [a for a in loop.answers[round(17.6 / CYCLE_S) :] if a.stop]
    assert after and after[-1].estr.startswith("insertion ended by a fault")
    moved = loop.poses[round(17.6 / CYCLE_S)][:3, 3] - loop.poses[-1][:3, 3]
    assert float(np.linalg.norm(moved)) < 1e-9  # nothing moved in the new session


def test_the_once_a_second_summary_names_the_phase_only_with_the_task_on() -> None:
    from fvs_rsi.service.runner import Service
    from fvs_rsi.service.udp import RsiDatagramProtocol

    for s, phase in ((_settings(), "approach"), (paper_settings(), None)):
        service = Service(s, vision=object())  # a stand-in: no camera is read here
        service.protocol = RsiDatagramProtocol(service.core, None, frozenset())
        assert service.summary_fields().get("insertion") == phase


def _stopped_with(loop: Loop, message: str) -> int:
    """The first Stop = 1 answer: it carries ``message``, and the step had ramped to rest."""
    stops = [k for k, a in enumerate(loop.answers) if a.stop]
    assert stops, "the service never answered Stop = 1"
    assert loop.answers[stops[0]].estr.startswith(message), loop.answers[stops[0]].estr
    assert float(np.linalg.norm(loop.steps[stops[0]])) == 0.0  # at rest when Stop = 1 goes out
    loop.assert_smooth()  # the stop ramped: every change within decel·τ²
    return stops[0]


def test_estimates_that_never_agree_at_the_standoff_give_up_after_lock_timeout_s() -> None:
    # Every 10th frame sees the hole 2.4 mm to the side (a flickering detector; under
    # max_jump_m): the fused estimate swings 0.8 mm, so no 10 frames in a row agree within
    # aligned_mm and the tool leaves the band with each: the hole never locks.
    outlier = HOLE @ make_transform(np.eye(3), (0.0024, 0.0, 0.0))
    loop = Loop(
        _settings(lock_timeout_s=3.0),
        visible=_in_range,
        hole=lambda k: outlier if (k // 8) % 10 == 0 else HOLE,
    )
    loop.run(round(20.0 / CYCLE_S))
    hook = loop.core.insertion
    assert hook is not None and hook.phase is Phase.DONE and not hook.machine.started
    why = "hole not locked within lock_timeout_s 3 s at the standoff"
    assert hook.machine.reason is not None and hook.machine.reason.startswith(why)
    assert hook.machine.time_s(20.0)["aligned"] > 3.0  # it did wait there first
    _stopped_with(loop, f"insertion aborted: {why}")
    assert _truth(loop)[:, 2].max() < -0.59  # it never moved in
    summary = hook.summary(20.0)
    assert summary["result"] == "aborted" and summary["reason"].startswith(why)


def test_a_camera_that_never_sees_the_hole_gives_up_after_approach_timeout_s() -> None:
    loop = Loop(_settings(approach_timeout_s=2.0), visible=lambda k, seen: False)
    loop.run(round(3.0 / CYCLE_S))
    hook = loop.core.insertion
    assert hook is not None and hook.phase is Phase.DONE and not hook.machine.started
    k = _stopped_with(loop, "insertion aborted: not aligned within approach_timeout_s 2 s")
    assert 2.0 < k * CYCLE_S < 2.1
    assert loop.core.reason is not None and "approach_timeout_s" in loop.core.reason


def test_doubtful_packets_holding_the_tool_in_the_hole_end_in_a_ramped_stop() -> None:
    # From 16 s (moving in) the robot's packets carry no RIst: every cycle is doubtful, the
    # path brakes and the supervisor ramps the step to zero. The insert waits stall_timeout_s,
    # aborts into the retract, which cannot move either: after its own stall_timeout_s the task
    # ends as a fault, the tool possibly still in the hole.
    k_doubt = round(16.0 / CYCLE_S)

    def packets(k: int, ipoc: int, t: np.ndarray) -> list[bytes]:
        if k < k_doubt:
            return [rist_packet(ipoc, t)]
        return [build_rob(RobotFrame(ipoc=str(ipoc), rist=None, delay=0))]

    loop = Loop(_settings(stall_timeout_s=1.0), visible=_in_range, packets=packets)
    loop.run(round(19.0 / CYCLE_S))
    hook = loop.core.insertion
    assert hook is not None and hook.phase is Phase.DONE and hook.machine.started
    assert hook.machine.reason == "insert held by doubtful cycles for stall_timeout_s 1 s"
    assert hook.machine.hard_fault == "retract held by doubtful cycles for stall_timeout_s 1 s"
    k = _stopped_with(loop, "insertion ended by a fault, the tool may be in the hole")
    assert 18.0 < k * CYCLE_S < 18.2  # 2 x stall_timeout_s after the doubt began
    moved = np.linalg.norm(loop.poses[-1][:3, 3] - loop.poses[k_doubt][:3, 3])
    assert moved < 0.002  # braked within 0.1 s at 20-45 mm/s, then held


def test_the_status_file_says_why_the_task_gave_up() -> None:
    from fvs_rsi.service.runner import Service
    from fvs_rsi.service.udp import RsiDatagramProtocol

    service = Service(_settings(approach_timeout_s=0.5), vision=object())  # no camera read
    service.protocol = RsiDatagramProtocol(service.core, None, frozenset())
    start = paper_scenario.flange_start_matrix()
    for k in range(round(1.0 / CYCLE_S)):  # the camera never sees the hole
        service.core.on_datagram(rist_packet(1000 + 4 * k, start), k * CYCLE_S)
    status = service.status_fields(service.summary_fields())
    why = "not aligned within approach_timeout_s 0.5 s"
    assert status["insertion"] == "done" and status["insertion_reason"] == why
    assert status["state"] == "stopped" and status["reason"] == f"insertion aborted: {why}"


def test_two_holes_in_view_taking_turns_end_in_a_ramped_stop_not_a_wait_for_ever() -> None:
    # From 7 s the detector finds a second hole 60 mm away, five frames each in turn: every
    # switch is a new hole (the core stops and resettles), so the tool never stays aligned.
    # Without approach_timeout_s the cell would wait in front of the wall for ever.
    second = HOLE @ make_transform(np.eye(3), (0.06, 0.0, 0.0))
    k_two = round(7.0 / CYCLE_S)
    loop = Loop(
        _settings(approach_timeout_s=15.0),
        visible=_in_range,
        hole=lambda k: second if k >= k_two and (k // 40) % 2 else HOLE,
    )
    loop.run(round(16.0 / CYCLE_S))
    hook = loop.core.insertion
    assert hook is not None and hook.phase is Phase.DONE and not hook.machine.started
    assert loop.core.counters.new_holes > 10
    k = _stopped_with(loop, "insertion aborted: not aligned within approach_timeout_s 15 s")
    assert 15.0 < k * CYCLE_S < 15.2
    assert _truth(loop)[:, 2].max() < -0.59  # it never moved in
