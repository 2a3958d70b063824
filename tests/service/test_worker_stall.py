"""The camera worker can never hold the robot's answers up: not by stopping mid-write in the
shared-memory handoff, not by dying and being restarted. Real worker process, real UDP on
loopback, the service on its event loop."""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pytest

from fvs_rsi.protocol.sen import parse_sen
from fvs_rsi.service.app import make_vision, serve_in_background
from fvs_rsi.service.bundled import demo_settings
from fvs_rsi.service.runner import Service
from fvs_rsi.vision.handoff import _LOCK, _OBS_AT
from fvs_rsi.vision.worker import VisionWorker
from sim import paper_scenario
from sim.synthetic_camera import SyntheticSourceFactory
from tests.helpers import CYCLE_S, rob_packet

# An answer gap this long is a stall of the service (3 cycles of loopback jitter and host
# freezes, measured here up to ~12 ms, fit well inside it); a restart on the event loop with
# the factory below blocks it for the spawned interpreter's whole start-up (≥ 100 ms here).
MAX_GAP_S = 0.06
MAX_TEST_S = 20.0  # a spawn under load may take seconds


@dataclass(frozen=True)
class BulkyCameraFactory(SyntheticSourceFactory):
    """The synthetic camera with a large description (a calibration table, a scene mesh):
    spawning its worker writes more than a pipe holds, so ``Process.start`` waits until the new
    interpreter has booted and read it."""

    table: np.ndarray = field(default_factory=lambda: np.zeros(1 << 20))  # 8 MB


async def _answer_gaps(
    service: Service,
    at_s: float,
    action: Callable[[], None] | None,
    done: Callable[[float], bool],
) -> list[float]:
    """Send a packet every 4 ms, calling ``action()`` once ``at_s`` into it, until ``done(t_s)``
    (at most MAX_TEST_S); the times between consecutive answers, s (the first from the start,
    the last to the end)."""
    assert service.local_addr is not None
    loop = asyncio.get_running_loop()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setblocking(False)
    sock.connect(service.local_addr)
    answered: list[float] = []

    def on_readable() -> None:
        while True:
            try:
                data = sock.recv(4096)
            except BlockingIOError:
                return
            parse_sen(data)
            answered.append(time.monotonic())

    loop.add_reader(sock.fileno(), on_readable)
    t = paper_scenario.flange_start_matrix()
    start = time.monotonic()
    try:
        k = 0
        while not done(time.monotonic() - start) and time.monotonic() - start < MAX_TEST_S:
            sock.send(rob_packet(4 * (k + 1), t))
            k += 1
            if action is not None and time.monotonic() - start >= at_s:
                action()
                action = None
            await asyncio.sleep(CYCLE_S)
    finally:
        loop.remove_reader(sock.fileno())
        sock.close()
    return list(np.diff([start, *answered, time.monotonic()]))


@pytest.mark.asyncio
async def test_a_worker_stopped_mid_write_does_not_hold_up_the_answers() -> None:
    settings = demo_settings(fps=30)
    vision = make_vision(settings)
    service = Service(settings, vision=vision)
    task = await serve_in_background(service)
    try:
        handoff = vision._handoff

        def stop_mid_write() -> None:
            # The worker descheduled for good in the middle of writing an observation: its
            # slot's counter left odd (as write() leaves it between its first and last store).
            assert vision.pid is not None
            os.kill(vision.pid, signal.SIGSTOP)
            (count,) = _LOCK.unpack_from(handoff._buf, _OBS_AT)
            _LOCK.pack_into(handoff._buf, _OBS_AT, count | 1)

        gaps = await _answer_gaps(service, 0.5, stop_mid_write, lambda t_s: t_s >= 1.5)
        assert _LOCK.unpack_from(handoff._buf, _OBS_AT)[0] & 1
        assert vision.poll() is None  # nothing half-written is read...
        assert max(gaps) < MAX_GAP_S, max(gaps)  # ...and nothing waits for it
    finally:
        if vision.pid is not None:
            os.kill(vision.pid, signal.SIGCONT)
        service.stop()
        await task


@pytest.mark.asyncio
async def test_restarting_a_dead_worker_does_not_hold_up_the_answers() -> None:
    settings = demo_settings(fps=30)
    vision = VisionWorker(
        settings.vision,
        settings.camera.mount,
        source_factory=BulkyCameraFactory(settings.vision, settings.camera.mount),
    )
    service = Service(settings, vision=vision)
    task = await serve_in_background(service)
    try:
        pid = vision.pid
        assert pid is not None
        # The supervisor looks at the worker once a second (SUMMARY_PERIOD_S); answered all
        # the while until the new worker is up.
        gaps = await _answer_gaps(
            service,
            0.3,
            lambda: os.kill(pid, signal.SIGKILL),
            lambda t_s: t_s > 0.5 and service.worker_restarts == 1 and vision.alive,
        )
        assert service.worker_restarts == 1 and vision.alive and vision.pid != pid
        assert max(gaps) < MAX_GAP_S, max(gaps)
    finally:
        service.stop()
        await task
