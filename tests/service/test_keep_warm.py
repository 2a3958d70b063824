"""Keep-warm (service/keep_warm.py): the rehearsal before each packet never reaches the robot.

Through real UDP on loopback, a robot thread that follows each answer (on a 4 ms clock) and a
camera that sees the paper's hole exactly from each published pose: the answers with keep-warm
on are byte for byte those with it off, and so are the real core's counters, records, listener
calls and camera calls; a failing rehearsal turns keep-warm off with one line; the spin ends at
its cap when no packet comes, and a stranger's datagram or a session gap changes nothing.
"""

from __future__ import annotations

import asyncio
import os
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest
import uvloop

from fvs_rsi.config import Settings
from fvs_rsi.control.rkorr import apply_relative_correction
from fvs_rsi.protocol.sen import parse_sen
from fvs_rsi.realtime import realtime_priority
from fvs_rsi.service.app import make_service, serve_in_background
from fvs_rsi.service.bundled import demo_settings
from fvs_rsi.service.core import ServiceCore
from fvs_rsi.service.events import CycleRecord, Reply
from fvs_rsi.service.keep_warm import KeepWarm, Rehearsal, keep_warm_for, keep_warm_wanted
from fvs_rsi.service.udp import RsiDatagramProtocol
from fvs_rsi.vision.observation import HoleObservation
from sim import paper_scenario
from tests.helpers import paper_settings, rob_packet, seen

LEAD_US, CAP_US = 1000, 2000


def settings(keep_warm: bool) -> Settings:
    return paper_settings(
        rsi={
            "keep_warm": "on" if keep_warm else "off",
            "keep_warm_lead_us": LEAD_US,
            "keep_warm_spin_cap_us": CAP_US,
        }
    )


class TruthCamera:
    """Sees the hole exactly from the pose published with every 8th answer, captured at that
    answer's receive time (so fused on a pose-history sample: the same whatever the timing)."""

    def __init__(self) -> None:
        self.published = 0
        self.polls = 0
        self._pose: tuple[float, np.ndarray] | None = None

    def publish_tcp_pose(self, time_s: float, t_base_tcp: np.ndarray) -> None:
        self.published += 1
        if self.published % 8 == 1:
            self._pose = (time_s, t_base_tcp.copy())

    def poll(self) -> HoleObservation | None:
        self.polls += 1
        pose, self._pose = self._pose, None
        if pose is None:
            return None
        return HoleObservation(self.published, pose[0], True, None, seen(pose[1]), 0.02, 0.95)


@dataclass
class Run:
    answers: list[bytes]
    protocol: RsiDatagramProtocol
    records: list[CycleRecord]
    heard: list[Reply]
    camera: TruthCamera
    stranger_answers: int = 0


def timeless(records: list[CycleRecord]) -> list[tuple[object, ...]]:
    """What a record says apart from the receive times (its time and the vision age)."""
    return [
        (
            r.ipoc,
            r.rist,
            r.error,
            r.korr,
            r.state,
            None if r.t_cam_hole is None else r.t_cam_hole.tobytes(),
        )
        for r in records
    ]


def closed_loop(
    cfg: Settings,
    cycles: int,
    *,
    sabotage: Callable[[KeepWarm], None] | None = None,
    gap_after: int | None = None,
    stranger_at: int | None = None,
) -> Run:
    """``cycles`` robot packets through a real socket; the robot applies each answer (BASE).
    ``gap_after``: the robot is silent 0.6 s (a new session) after that many packets;
    ``stranger_at``: another source sends a packet just before that one."""
    records: list[CycleRecord] = []
    heard: list[Reply] = []
    camera = TruthCamera()
    keep_warm = keep_warm_for(cfg) if cfg.rsi.keep_warm == "on" else None
    if sabotage is not None:
        assert keep_warm is not None
        sabotage(keep_warm)
    answers: list[bytes] = []
    stranger_answers = 0

    def robot(addr: tuple[str, int]) -> None:
        nonlocal stranger_answers
        t = paper_scenario.flange_start_matrix()
        with (
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock,
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as other,
        ):
            sock.settimeout(1.0)
            other.settimeout(0.05)
            due = time.monotonic()
            for k in range(cycles):
                if k == stranger_at:
                    other.sendto(rob_packet(4 * (k + 1), t), addr)
                    time.sleep(0.001)
                sock.sendto(rob_packet(4 * (k + 1), t), addr)
                data = sock.recv(4096)
                answers.append(data)
                korr = parse_sen(data).rkorr.as_tuple()
                t = apply_relative_correction(t, np.array(korr[:3]) * 1e-3, korr[3:], "base")
                due += 0.004
                if k + 1 == gap_after:
                    due += 0.6
                time.sleep(max(0.0, due - time.monotonic()))
            time.sleep(0.02)  # the last spin runs to its cap before the socket closes
            if stranger_at is not None:
                try:
                    other.recv(4096)
                    stranger_answers += 1
                except TimeoutError:
                    pass

    async def scenario() -> RsiDatagramProtocol:
        loop = asyncio.get_running_loop()
        transport, protocol = await loop.create_datagram_endpoint(
            lambda: RsiDatagramProtocol(
                ServiceCore(cfg, records=records),
                camera,
                ["127.0.0.1"],
                [lambda _now_s, reply: heard.append(reply)],
                keep_warm=keep_warm,
            ),
            local_addr=("127.0.0.1", 0),
        )
        try:
            await asyncio.to_thread(robot, transport.get_extra_info("sockname"))
        finally:
            transport.close()
        return protocol

    protocol = uvloop.run(scenario())
    return Run(answers, protocol, records, heard, camera, stranger_answers)


def test_the_robot_gets_the_same_bytes_with_keep_warm_on_and_off() -> None:
    off = closed_loop(settings(False), 400)
    on = closed_loop(settings(True), 400)
    assert len(on.answers) == len(off.answers) == 400
    moving = [a for a in off.answers if b'X="0.0000"' not in a]
    assert len(moving) > 300  # the servo is steering: the answers are worth comparing
    assert on.answers == off.answers
    assert on.protocol.core.counters == off.protocol.core.counters
    assert timeless(on.records) == timeless(off.records) and len(on.records) == 400
    assert [r.payload for r in on.heard] == off.answers  # each listener call once, as off
    assert (on.camera.published, on.camera.polls) == (off.camera.published, off.camera.polls)
    kw = on.protocol.keep_warm
    assert kw is not None and kw.enabled
    # It did run: most packets were replayed on the shadow, and spins ended on the packet (how
    # many depends on the robot thread's clock, which shares this process's GIL, and the load).
    assert kw.counts.rehearsals > 200
    assert kw.counts.woke_on_packet > 0


def test_the_shadow_is_a_replica_one_packet_behind_that_shares_nothing() -> None:
    real = ServiceCore(paper_settings())
    shadow = ServiceCore(paper_settings())
    rehearsal = Rehearsal(shadow)
    t = paper_scenario.flange_start_matrix()
    for k in range(300):
        if k % 8 == 1:  # after a packet, as the edge takes them in
            real.on_observation(k * 0.004, True, seen(t), 0.95)
            rehearsal.note_observation(k * 0.004, True, seen(t), 0.95)
        packet = rob_packet(4 * (k + 1), t)
        rehearsal.run()  # the previous packet, then the observation after it
        reply = real.on_datagram(packet, k * 0.004)
        assert reply is not None
        rehearsal.note(packet, k * 0.004)
        korr = parse_sen(reply.payload).rkorr.as_tuple()
        t = apply_relative_correction(t, np.array(korr[:3]) * 1e-3, korr[3:], "base")
    assert shadow.counters.cycles == real.counters.cycles - 1
    assert rehearsal.run() == 1
    rehearsal.catch_up()
    assert shadow.counters == real.counters
    assert shadow.session_counters == real.session_counters
    assert shadow.fusion.counts == real.fusion.counts


def test_a_frame_is_replayed_after_the_next_answer_not_in_the_lead_before_it() -> None:
    """The rehearsal before a packet replays the packet before it; the frame the real core took
    in after that packet is owed until catch_up (the edge calls it after the next answer), and
    then the shadow has both, in the real core's order."""
    shadow = ServiceCore(paper_settings())
    rehearsal = Rehearsal(shadow)
    t = paper_scenario.flange_start_matrix()

    def packet_and_frame(k: int) -> None:  # as the edge notes them: the packet, then the frame
        rehearsal.note(rob_packet(4 * k, t), 0.004 * k)
        rehearsal.note_observation(0.004 * k, True, seen(t), 0.95)

    packet_and_frame(1)
    assert rehearsal.run() == 1
    assert shadow.counters.cycles == 1 and shadow.fusion.counts["accepted"] == 0
    rehearsal.catch_up()
    assert shadow.fusion.counts["accepted"] == 1
    rehearsal.catch_up()  # owed once
    assert shadow.fusion.counts["accepted"] == 1
    # A run with two packets noted (no rehearsal between them): the first one's frame between
    # the two, the second's owed.
    packet_and_frame(2)
    packet_and_frame(3)
    assert rehearsal.run() == 2
    assert shadow.counters.cycles == 3 and shadow.fusion.counts["accepted"] == 2
    rehearsal.catch_up()
    assert shadow.fusion.counts["accepted"] == 3


def test_a_shadow_with_a_record_sink_is_refused() -> None:
    with pytest.raises(ValueError, match="no record sink"):
        Rehearsal(ServiceCore(paper_settings(), records=[]))


def _break_shadow(keep_warm: KeepWarm) -> None:  # fails in the timer's rehearsal
    keep_warm._rehearsal._shadow.session = None  # type: ignore[assignment]


def _break_notes(keep_warm: KeepWarm) -> None:  # fails on the answer's path, noting the packet
    keep_warm._rehearsal._pending = None  # type: ignore[assignment]


@pytest.mark.parametrize(
    ("sabotage", "error"), [(_break_shadow, "AttributeError"), (_break_notes, "TypeError")]
)
def test_a_failing_keep_warm_turns_itself_off_with_one_line(
    capsys: pytest.CaptureFixture[str], sabotage: Callable[[KeepWarm], None], error: str
) -> None:
    off = closed_loop(settings(False), 120)
    capsys.readouterr()
    broken = closed_loop(settings(True), 120, sabotage=sabotage)
    lines = [line for line in capsys.readouterr().out.splitlines() if "keep-warm" in line]
    assert len(lines) == 1 and "its rehearsal failed" in lines[0] and error in lines[0]
    kw = broken.protocol.keep_warm
    assert kw is not None and not kw.enabled and kw.counts.rehearsals == 0
    assert broken.answers == off.answers
    assert broken.protocol.core.counters == off.protocol.core.counters
    assert broken.protocol.core.counters.hard_stops == 0


def test_the_spin_ends_at_its_cap_when_no_packet_comes() -> None:
    run = closed_loop(settings(True), 1)
    kw = run.protocol.keep_warm
    assert kw is not None
    assert (kw.counts.capped, kw.counts.woke_on_packet, kw.counts.rehearsals) == (1, 0, 1)
    # From the timer (set 0.6 ms early, uvloop's timers are whole ms: up to 0.43 ms earlier
    # still) through the lead and on to the cap after the rehearsal's time; then the loop waits
    # as usual (1 ms for the scheduler on a loaded machine).
    assert kw.counts.spin_ns < (0.0006 + 0.00043 + CAP_US * 1e-6 + 0.001) * 1e9


def test_a_session_gap_and_a_stranger_change_nothing_the_robot_gets() -> None:
    kwargs = {"gap_after": 100, "stranger_at": 150}
    off = closed_loop(settings(False), 220, **kwargs)  # type: ignore[arg-type]
    on = closed_loop(settings(True), 220, **kwargs)  # type: ignore[arg-type]
    assert on.answers == off.answers
    assert on.protocol.core.counters == off.protocol.core.counters
    assert on.protocol.core.counters.sessions == 2
    assert on.protocol.dropped_not_owner == off.protocol.dropped_not_owner == 1
    assert on.stranger_answers == off.stranger_answers == 0
    kw = on.protocol.keep_warm
    assert kw is not None and kw.enabled
    assert kw.counts.capped >= 1  # the gap: that spin gave up at the cap
    assert abs(kw.cycle_s - 0.004) < 0.0005  # the measured cycle: the robot's, not the gap's


def test_a_packet_read_late_does_not_put_the_next_rehearsal_late() -> None:
    """The robot's clock is regular: a packet the service read 1.5 ms late (the VM held it up)
    must not move the next rehearsal onto the next packet, which comes on time."""

    async def rehearsal_times() -> list[float]:
        loop = asyncio.get_running_loop()
        kw = keep_warm_for(settings(True))
        assert kw is not None
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            kw.attach(loop, sock.fileno())
            at = []
            t0 = time.monotonic() + 10.0  # timers far off: none runs meanwhile
            arrivals = [t0 + 0.004 * k for k in range(20)]
            arrivals[10] += 0.0015  # read late
            arrivals[15] -= 0.0003  # the robot's clock a little earlier from here on
            arrivals[16:] = [a - 0.0003 for a in arrivals[16:]]
            for k, now_s in enumerate(arrivals):
                kw.after_answer(rob_packet(4 * (k + 1), None), now_s, None)
                at.append(kw._rehearse_at_s)
            kw.close()
            return [a - t0 for a in at]

    at = uvloop.run(rehearsal_times())
    lead_s = LEAD_US * 1e-6
    for k in (9, 10, 11, 14):  # on the regular clock, the late packet notwithstanding
        assert abs(at[k] - (0.004 * (k + 1) - lead_s)) < 0.0001, k
    for k in (15, 16, 19):  # an earlier clock is followed at once
        assert abs(at[k] - (0.004 * (k + 1) - 0.0003 - lead_s)) < 0.0001, k


@pytest.mark.parametrize(
    ("mode", "sched_fifo", "cpus", "runs"),
    [
        ("auto", True, 2, True),  # a cell PC: SCHED_FIFO and a core for the camera worker
        ("auto", False, 8, False),  # the default scheduler preempts the spin
        ("auto", True, 1, False),  # one CPU: the spin would be the camera worker's time
        ("on", False, 1, True),
        ("off", True, 8, False),
    ],
)
def test_keep_warm_runs_by_default_only_where_its_spin_is_not_preempted(
    mode: str, sched_fifo: bool, cpus: int, runs: bool
) -> None:
    rsi = paper_settings(rsi={"keep_warm": mode}).rsi
    assert keep_warm_wanted(rsi, sched_fifo, cpus)[0] is runs


def fifo_permitted() -> bool:
    with realtime_priority(10) as problem:
        return problem is None


@pytest.mark.skipif(
    len(os.sched_getaffinity(0)) < 2 or not fifo_permitted(), reason="needs SCHED_FIFO, 2 CPUs"
)
def test_a_service_at_sched_fifo_keeps_warm_with_the_default_config() -> None:
    """What `serve` does with no keep_warm key: on at the priority a cell runs it at, off
    without it, and the serving line says which and why."""

    async def served(priority: int) -> KeepWarm | None:
        service = make_service(demo_settings(realtime_priority=priority), None, with_vision=False)
        task = await serve_in_background(service)
        protocol = service.protocol
        assert protocol is not None
        warm = protocol.keep_warm
        assert warm is service.keep_warm
        service.stop()
        assert await task == 0
        return warm

    assert uvloop.run(served(10)) is not None
    assert uvloop.run(served(0)) is None
