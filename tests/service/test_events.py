"""ServiceCore's CycleEvent per answer, its record sink, and its configuration from sections."""

from __future__ import annotations

import collections

import pytest

from fvs_rsi.config import CameraConfig, ControlConfig
from fvs_rsi.control.supervisor import State
from fvs_rsi.service.core import ServiceCore
from fvs_rsi.service.events import CycleRecord, EventKind
from sim import paper_scenario
from tests.helpers import CYCLE_S, paper_settings, rob_packet, seen

START = paper_scenario.flange_start_matrix()


def tracking_core(records: collections.deque[CycleRecord] | None = None) -> ServiceCore:
    return ServiceCore(paper_settings(), records=records)


def test_each_answer_says_what_it_was_and_what_changed() -> None:
    core = tracking_core()
    first = core.on_datagram(rob_packet(1000, START), 0.0)
    assert first is not None
    e = first.event
    assert e.kind is EventKind.CYCLE and e.session_started and not e.robot_missed
    assert e.error_norm is None and e.state is State.WAITING and not e.stop
    core.on_observation(0.0, True, seen(START), 0.95)
    second = core.on_datagram(rob_packet(1004, START), CYCLE_S)
    assert second is not None and second.event.state is State.TRACKING
    assert second.event.error_norm is not None and second.event.error_norm > 0.01
    assert not second.event.session_started
    dup = core.on_datagram(rob_packet(1004, START), CYCLE_S + 1e-4)
    assert dup is not None and dup.event.kind is EventKind.ZERO and dup.event.error_norm is None


def test_missed_answers_are_told_not_inferred_from_counters() -> None:
    core = tracking_core()
    core.on_datagram(rob_packet(1000, START), 0.0)
    core.on_datagram(rob_packet(1004, START), CYCLE_S)  # learns the IPOC step: 4
    skipped = core.on_datagram(rob_packet(1016, START), 4 * CYCLE_S)  # two cycles never came
    assert skipped is not None and skipped.event.robot_missed
    later = core.on_datagram(rob_packet(1020, START, delay=1), 5 * CYCLE_S)  # its Delay rose
    assert later is not None and later.event.robot_missed
    steady = core.on_datagram(rob_packet(1024, START, delay=1), 6 * CYCLE_S)
    assert steady is not None and not steady.event.robot_missed


def test_a_silence_starts_a_session_and_a_stop_is_told() -> None:
    core = tracking_core()
    core.on_datagram(rob_packet(1000, START), 0.0)
    after_gap = core.on_datagram(rob_packet(5000, START), 2.0)
    assert after_gap is not None and after_gap.event.session_started
    core.request_stop("test over")
    events = []
    for k in range(1, 40):
        reply = core.on_datagram(rob_packet(5000 + 4 * k, START), 2.0 + k * CYCLE_S)
        assert reply is not None
        events.append(reply.event)
    assert all(e.stop for e in events) and events[-1].state is State.STOPPED
    assert events[-1].reason == "test over" and core.reason == "test over"


def test_records_go_to_the_sink_given_at_construction() -> None:
    records: collections.deque[CycleRecord] = collections.deque()
    core = tracking_core(records)
    for k in range(3):
        core.on_datagram(rob_packet(1000 + 4 * k, START), k * CYCLE_S)
    core.on_datagram(rob_packet(1008, START), 3 * CYCLE_S)  # a duplicate: no record
    assert [r.ipoc for r in records] == ["1000", "1004", "1008"] and core.records is records


def test_sections_configure_the_core_and_the_environment_is_not_read(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("FVS_CONTROL__V_MAX", "0.0001")  # would cap steps at 0.4 µm if read
    camera = CameraConfig(mount=paper_scenario.CAMERA_MOUNT)
    core = ServiceCore(control=ControlConfig(beta_p=0.01, beta_r=0.01), camera=camera)
    for k in range(200):
        core.on_observation(k * CYCLE_S, True, seen(START), 0.95)
        core.on_datagram(rob_packet(1000 + 4 * k, START), k * CYCLE_S)
    # The default v_max (0.05 m/s) allows 0.2 mm per cycle; the environment's would not.
    assert core.counters.max_step_mm > 0.01
    assert core.state is State.TRACKING
