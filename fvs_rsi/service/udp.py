"""The asyncio edge: a DatagramProtocol that does each packet's whole work inline.

No task, queue or await per packet (as aioquic's adapter does it): ``datagram_received`` reads
the newest vision observation from the shared-memory handoff, calls the pure core with the
receive time, sends the answer to the packet's source address, and only then hands the TCP pose
to the camera worker and notes how long the answer took.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np

from fvs_rsi.service.core import ServiceCore
from fvs_rsi.service.events import Reply
from fvs_rsi.vision.observation import HoleObservation

# Told of every answer sent: (receive time, s; the reply with its CycleEvent).
ReplyListener = Callable[[float, Reply], None]


class ObservationSource(Protocol):
    """What the protocol needs of the vision worker (fvs_rsi.vision.worker.VisionWorker)."""

    def poll(self) -> HoleObservation | None: ...  # never blocks

    def publish_tcp_pose(self, time_s: float, t_base_tcp: np.ndarray) -> None: ...


class RsiDatagramProtocol(asyncio.DatagramProtocol):
    def __init__(
        self,
        core: ServiceCore,
        vision: ObservationSource | None,
        allowed_robots: frozenset[str],
        listeners: Sequence[ReplyListener] = (),
    ) -> None:
        self.core = core
        self._listeners = listeners  # the Service's list: subscribed later still count
        self.vision = vision
        self._allowed = allowed_robots
        self.transport: asyncio.DatagramTransport | None = None
        self.robot_addr: tuple[str, int] | None = None
        self.dropped_not_allowed = 0
        self.send_errors = 0
        self.vision_frames = 0
        self.answer_times_ns: list[int] = []  # this summary window's answer times
        self.last_packet_s: float | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        # uvloop's UDPTransport has the DatagramTransport methods without subclassing it.
        self.transport = transport  # type: ignore[assignment]

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        t0_ns = time.perf_counter_ns()
        if self._allowed and addr[0] not in self._allowed:
            self.dropped_not_allowed += 1
            return
        vision = self.vision
        if vision is not None:
            obs = vision.poll()
            if obs is not None:
                self.vision_frames += 1
                self.core.on_observation(obs.capture_time_s, obs.found, obs.t_cam_hole, obs.quality)
        now_s = time.monotonic()
        reply = self.core.on_datagram(data, now_s)
        if reply is None:
            return
        assert self.transport is not None
        self.transport.sendto(reply.payload, addr)
        self.answer_times_ns.append(time.perf_counter_ns() - t0_ns)
        self.robot_addr = addr
        self.last_packet_s = now_s
        if vision is not None and reply.t_base_tcp is not None:
            vision.publish_tcp_pose(now_s, reply.t_base_tcp)
        for listener in self._listeners:
            listener(now_s, reply)

    def error_received(self, exc: Exception) -> None:
        # uvloop >= 0.21 reports a failed send here instead of closing the transport.
        self.send_errors += 1
