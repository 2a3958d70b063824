"""Hostile input: datagrams from addresses not allowed, and a burst of hostile datagrams (billion
laughs, XXE, deep nesting, 64 KiB junk, truncated XML, NaN/inf values, IPOC-less, wrong root)
from the robot's own address, interleaved with the robot's packets every 4 ms."""

from __future__ import annotations

import asyncio
import collections
import json
import socket
import statistics
import sys
import time
from pathlib import Path

import pytest

from fvs_rsi.protocol.sen import parse_sen
from fvs_rsi.service.app import serve_in_background
from fvs_rsi.service.bundled import demo_settings
from fvs_rsi.service.core import CycleRecord, ServiceCore
from fvs_rsi.service.runner import Service
from sim import paper_scenario
from tests.protocol.samples import HOSTILE
from tests.reliability import checks
from tests.reliability.hostile_sender import payloads
from tests.reliability.udp_runs import Session, run_sessions
from tests.timing_floor import late_cycles_floor

# SCHED_FIFO where permitted (root here and in CI), as a cell runs it: the flood must not cost
# the robot a cycle, and without it this VM's scheduler alone does.
SETTINGS = demo_settings(realtime_priority=10)
ROOT = Path(__file__).resolve().parents[2]
ROB = (
    b'<Rob Type="KUKA"><RIst X="1400.0" Y="0.0" Z="1200.0" A="0.0" B="0.0" C="0.0"/>'
    b'<Delay D="0"/><IPOC>%d</IPOC></Rob>'
)


def test_each_hostile_datagram_is_rejected_in_well_under_a_millisecond(figures) -> None:
    core = ServiceCore(SETTINGS)
    worst_us = {}
    for name, (data, _, _) in HOSTILE.items():
        durations = []
        for _ in range(21):
            t0 = time.perf_counter()
            reply = core.on_datagram(data, 0.0)
            durations.append(time.perf_counter() - t0)
            if reply is not None:  # an IPOC was readable: a zero answer to it, nothing else
                answer = parse_sen(reply.payload)
                assert answer.rkorr.as_tuple() == (0.0,) * 6 and not answer.stop
        worst_us[name] = statistics.median(durations) * 1e6
    # The bound is the requirement itself; the figures (tens of µs) are in docs/reliability.md.
    assert max(worst_us.values()) < 1000.0, worst_us
    assert core.counters.cycles == 0  # none of them became a robot cycle
    slowest = max(worst_us, key=worst_us.__getitem__)
    figures.update(
        scenario="hostile datagrams, one by one (ServiceCore.on_datagram, median of 21)",
        rejected=f"{len(HOSTILE)} kinds",
        median_us={k: round(v, 1) for k, v in worst_us.items()},
        slowest=f"{slowest}: {worst_us[slowest]:.1f} µs",
    )


def test_junk_neither_opens_nor_keeps_alive_an_rsi_session() -> None:
    """The robot stops RSI and starts it again a second later, from the same IPOC; junk from its
    address kept coming in between. The silence still ends the session: the new one starts from
    rest (not one stale packet after another), and the counts go on across both."""
    tau = SETTINGS.control.cycle_s
    records: collections.deque[CycleRecord] = collections.deque()
    core = ServiceCore(SETTINGS, records=records)
    core.hold_hole(paper_scenario.hole_in_base())
    for k in range(50):
        core.on_datagram(ROB % (1_000_000 + 4 * k), k * tau)
    for j in range(250):
        assert core.on_datagram(b"\x00 not xml at all", 0.2 + j * tau) is None
    answer = parse_sen(core.on_datagram(ROB % 1_000_000, 1.3).payload)
    assert answer.ipoc == "1000000" and not answer.stop
    assert core.counters.sessions == 2 and core.counters.unanswerable == 250
    assert core.session.packets == 50 + 250 + 1 and core.session.stale == 0
    first = checks.sent_steps([records[-1]], SETTINGS)  # the camera's motion, from rest
    dv_m = SETTINGS.safety.decel * tau * tau
    assert 0.0 < first.camera_mm[0] * 1e-3 <= dv_m + checks.WIRE_M


@pytest.mark.asyncio
async def test_datagrams_from_addresses_not_allowed_are_ignored_and_counted(figures) -> None:
    s = SETTINGS.model_copy(
        update={"rsi": SETTINGS.rsi.model_copy(update={"allowed_robots": ["127.0.0.1"]})}
    )
    service = Service(s)  # no camera: what is checked here happens before the core
    task = await serve_in_background(service)
    assert service.local_addr is not None
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        stranger.bind(("127.0.0.2", 0))  # a second loopback address: another host
        stranger.setblocking(False)
        robot.setblocking(False)
        loop = asyncio.get_running_loop()
        for k in range(50):
            stranger.sendto(ROB % (100 + k), service.local_addr)
        stranger.sendto(HOSTILE["billion laughs"][0], service.local_addr)
        robot.sendto(ROB % 1000, service.local_addr)
        answer = parse_sen(await asyncio.wait_for(loop.sock_recv(robot, 2048), 2.0))
        assert answer.ipoc == "1000"
        # The stranger's datagrams came first and were handled in order, before the robot's:
        # all of them dropped; an answer to any would be in its loopback buffer by now.
        assert service.protocol is not None and service.protocol.dropped_not_allowed == 51
        with pytest.raises(BlockingIOError):
            stranger.recv(2048)  # not one answer to the stranger
    finally:
        stranger.close()
        robot.close()
        service.stop()
        assert await task == 0
    totals = service.totals()
    assert totals["dropped_not_allowed"] == 51
    assert totals["packets"] == 1 and totals["parse_errors"] == 0  # never reached the parser
    figures.update(
        scenario="datagrams from 127.0.0.2 (not in allowed_robots)",
        rejected=f"{totals['dropped_not_allowed']} dropped and counted, 0 answered",
    )


@pytest.mark.asyncio
async def test_hostile_burst_interleaved_with_the_robot(tmp_path: Path, figures) -> None:
    """The emulator drives the service (with its camera) every 4 ms while another process
    floods hostile datagrams from the robot's own address at 1 kHz (4 per robot cycle)."""
    seconds = 4.0
    started: asyncio.Future[int] = asyncio.get_running_loop().create_future()

    def start_flood(service: Service, elapsed_s: float) -> None:
        if not started.done() and service.local_addr is not None:
            started.set_result(service.local_addr[1])

    async def run_flood() -> dict[str, int]:
        port = await started
        proc = await asyncio.create_subprocess_exec(
            sys.executable,
            "-m",
            "tests.reliability.hostile_sender",
            str(port),
            str(seconds - 1.5),
            "1000",
            stdout=asyncio.subprocess.PIPE,
            cwd=ROOT,
        )
        out, _ = await proc.communicate()
        return json.loads(out)

    flooding = asyncio.create_task(run_flood())
    run = await run_sessions(SETTINGS, tmp_path, [Session(seconds)], on_progress=start_flood)
    sent = await asyncio.wait_for(flooding, 30)
    emu = run.sessions[0].emu
    totals = run.totals
    assert run.exit_code == 0 and run.sessions[0].exit_code == 0 and not emu["stopped"]
    n_hostile = sum(sent.values())
    assert n_hostile >= 1000 and "(send buffer full)" not in sent
    # Every hostile datagram that reached the service was refused; none became a robot cycle.
    # Once the robot owns the session they come from another port of its address and are
    # dropped before the parser (issue #13); any before that were refused by it. During a VM
    # stall the kernel may drop a few (a 1 kHz flood with 60 KiB datagrams fills the socket's
    # receive buffer in ~15 ms): UDP's own loss, not the service's.
    seen = totals["dropped_not_owner"] + totals["parse_errors"]
    assert 0.95 * n_hostile <= seen <= n_hostile
    assert totals["cycles"] + totals["zero_answers"] + totals["unanswerable"] == totals["packets"]
    assert totals["packets"] == emu["cycles"] + totals["parse_errors"]
    # Every good packet answered within its cycle, with its own IPOC: but for this VM's own
    # floor of late cycles, which a bare echo shows too (tests/timing_floor.py).
    assert emu["late"] <= late_cycles_floor(emu["cycles"]), emu
    assert emu["answered"] + emu["late"] == emu["cycles"]
    assert set(emu["invalid"]) <= {"stale_ipoc"} and not emu["protocol_errors"]
    steps = checks.sent_steps(run.records, SETTINGS)
    checks.assert_within_limits(steps, SETTINGS)
    checks.assert_emulator_within_limits(emu, SETTINGS)
    figures.update(
        scenario="hostile burst at 1 kHz from the robot's address, interleaved with 4 ms cycles",
        cycles=emu["cycles"],
        late=emu["late"],
        rejected=f"{seen} of {n_hostile} seen, all dropped ({len(payloads())} kinds)",
        rtt_p99_us=emu["rtt_us"]["p99"],
        rtt_max_us=emu["rtt_us"]["max"],
        **checks.step_figures(steps),
    )
