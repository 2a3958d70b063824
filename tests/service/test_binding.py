"""One robot per session: sources admitted, dropped and re-bound (pure), and over real UDP."""

from __future__ import annotations

import asyncio
import socket

import pytest

from fvs_rsi.config import Settings
from fvs_rsi.protocol.sen import parse_sen
from fvs_rsi.robot_address import format_robot, parse_robot
from fvs_rsi.service.app import serve_in_background
from fvs_rsi.service.binding import RobotBinding
from fvs_rsi.service.runner import Service

GAP_S = 0.5


def test_entries_are_ip_or_ip_port() -> None:
    assert parse_robot("127.0.0.1") == ("127.0.0.1", None)
    assert parse_robot("127.0.0.1:49152") == ("127.0.0.1", 49152)
    assert parse_robot("[::1]:7") == ("::1", 7)
    assert parse_robot("::1") == ("::1", None)
    assert format_robot("::1", 7) == "[::1]:7"
    for bad in ("127.0.0.1:0", "127.0.0.1:70000", "robot:1", "[::1]7", "127.0.0.1:+5", ""):
        with pytest.raises(ValueError):
            parse_robot(bad)


def test_config_refuses_a_bad_entry_and_normalises_good_ones() -> None:
    s = Settings(rsi={"allowed_robots": ["127.0.0.1:49152", "::1"]})
    assert s.rsi.allowed_robots == ["127.0.0.1:49152", "::1"]
    with pytest.raises(ValueError, match="ip:port"):
        Settings(rsi={"allowed_robots": ["127.0.0.1:x"]})


def robot_packet(b: RobotBinding, source: tuple[str, int], now_s: float) -> bool:
    """A well-formed packet: admitted, and then claimed as the core took it."""
    if b.admit(source, now_s):
        b.claim(source, now_s)
        return True
    return False


def test_first_allowed_source_owns_the_session_until_it_falls_silent() -> None:
    b = RobotBinding([], GAP_S)
    assert b.admit(("127.0.0.9", 7), 0.0)  # junk before any session: to the core (no claim)
    assert robot_packet(b, ("127.0.0.1", 5000), 0.0)
    assert not b.admit(("127.0.0.1", 5001), 0.001)  # same address, other port
    assert not b.admit(("127.0.0.2", 5000), 0.002)  # other address
    assert robot_packet(b, ("127.0.0.1", 5000), 0.004)
    assert b.dropped_not_owner == 2
    # The other source keeps sending: it never takes over while the robot talks...
    assert not robot_packet(b, ("127.0.0.1", 5001), 0.4)
    # ...but a robot restarting from a new port after the session gap opens a new session.
    assert robot_packet(b, ("127.0.0.1", 6000), 0.004 + GAP_S + 0.001)
    assert b.owner == ("127.0.0.1", 6000)
    assert not b.admit(("127.0.0.1", 5000), 0.6)


def test_allowed_entries_filter_by_address_or_by_source() -> None:
    b = RobotBinding(["127.0.0.1:5000", "127.0.0.3"], GAP_S)
    assert not b.admit(("127.0.0.1", 5001), 0.0)
    assert b.dropped_not_allowed == 1 and b.owner is None
    assert robot_packet(b, ("127.0.0.1", 5000), 0.0)
    assert not b.admit(("127.0.0.3", 9), 0.001)  # allowed, but not the owner
    assert (b.dropped_not_allowed, b.dropped_not_owner) == (1, 1)


def test_warnings_at_most_once_a_second() -> None:
    b = RobotBinding([], GAP_S)
    assert [b.warning_due(t) for t in (0.0, 0.5, 0.99, 1.0, 1.5, 2.1)] == [
        True,
        False,
        False,
        True,
        False,
        True,
    ]


ROB = b'<Rob Type="KUKA"><RIst X="1400" Y="0" Z="1200" A="0" B="90" C="0"/><IPOC>%d</IPOC></Rob>'


@pytest.mark.asyncio
@pytest.mark.parametrize("allowed", [[], ["127.0.0.1"]])
async def test_a_second_sender_on_the_robots_address_is_never_answered(allowed) -> None:
    s = Settings(rsi={"host": "127.0.0.1", "port": 0, "allowed_robots": allowed})
    service = Service(s)
    task = await serve_in_background(service)
    assert service.local_addr is not None
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(3)]
    robot, other, restarted = socks
    loop = asyncio.get_running_loop()
    try:
        for sock in socks:
            sock.bind(("127.0.0.1", 0))
            sock.setblocking(False)
        for k in range(20):
            robot.sendto(ROB % (1000 + 4 * k), service.local_addr)
            other.sendto(ROB % (1000 + 4 * k + 2), service.local_addr)
            answer = parse_sen(await asyncio.wait_for(loop.sock_recv(robot, 2048), 2.0))
            assert answer.ipoc == str(1000 + 4 * k)
            await asyncio.sleep(0.004)
        await asyncio.sleep(0.1)
        with pytest.raises(BlockingIOError):
            other.recv(2048)
        assert service.core.session.packets == 20  # the other's packets never reached the core
        await asyncio.sleep(0.6)  # the robot falls silent: the session ends
        restarted.sendto(ROB % 7, service.local_addr)
        answer = parse_sen(await asyncio.wait_for(loop.sock_recv(restarted, 2048), 2.0))
        assert answer.ipoc == "7"
        robot.sendto(ROB % 1100, service.local_addr)  # the old port is now the stranger
        await asyncio.sleep(0.1)
        with pytest.raises(BlockingIOError):
            robot.recv(2048)
    finally:
        for sock in socks:
            sock.close()
        service.stop()
        assert await task == 0
    totals = service.totals()
    assert totals["dropped_not_owner"] == 21 and totals["dropped_not_allowed"] == 0
    assert totals["sessions"] == 2


@pytest.mark.asyncio
async def test_an_internal_error_stops_the_robot_at_once_and_is_counted() -> None:
    s = Settings(rsi={"host": "127.0.0.1", "port": 0})
    service = Service(s)
    task = await serve_in_background(service)
    assert service.local_addr is not None and service.protocol is not None
    core = service.core

    def broken(data: bytes, now_s: float):
        raise RuntimeError("boom")

    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    loop = asyncio.get_running_loop()
    try:
        robot.bind(("127.0.0.1", 0))
        robot.setblocking(False)
        working = core.on_datagram
        core.on_datagram = broken  # type: ignore[method-assign]
        robot.sendto(ROB % 1000, service.local_addr)
        await asyncio.sleep(0.1)
        core.on_datagram = working  # type: ignore[method-assign]
        robot.sendto(ROB % 1004, service.local_addr)
        answer = parse_sen(await asyncio.wait_for(loop.sock_recv(robot, 2048), 2.0))
        assert answer.ipoc == "1004" and answer.stop and "internal error" in (answer.estr or "")
    finally:
        robot.close()
        service.stop()
        assert await task == 0
    assert service.totals()["hard_stops"] == 1
