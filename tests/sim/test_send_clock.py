"""The send-deadline wait: never early, reads what arrives while it waits."""

import asyncio
import socket
import time

import pytest

from sim.send_clock import coarse_wait, fine_wait


def test_fine_wait_reaches_the_deadline_and_reads_what_arrives():
    rx, tx = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
    rx.setblocking(False)
    got: list[bytes] = []

    def poll() -> None:
        while True:
            try:
                got.append(rx.recv(100))
            except BlockingIOError:
                return

    try:
        tx.send(b"waiting already")  # read by the first poll, even past the deadline
        assert fine_wait(time.perf_counter() - 1.0, rx.fileno(), poll, 0.0002) > 0.0
        assert got == [b"waiting already"]
        target = time.perf_counter() + 0.005
        tx.send(b"during the wait")
        reached = fine_wait(target, rx.fileno(), poll, 0.0002)
        assert reached >= target
        assert got == [b"waiting already", b"during the wait"]
    finally:
        rx.close()
        tx.close()


@pytest.mark.asyncio
async def test_coarse_wait_sleeps_on_the_loop_and_always_yields():
    loop = asyncio.get_running_loop()
    ran: list[str] = []
    loop.call_soon(ran.append, "other callback")
    await coarse_wait(time.perf_counter() - 1.0, 0.002)  # already late: still yields once
    assert ran == ["other callback"]
    target = time.perf_counter() + 0.02
    await coarse_wait(target, 0.01)
    assert time.perf_counter() >= target - 0.01 - 0.0015  # libuv timers count whole ms
