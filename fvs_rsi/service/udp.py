"""The asyncio edge: a DatagramProtocol that does each packet's whole work inline.

No task, queue or await per packet (as aioquic's adapter does it): ``datagram_received`` calls
the pure core with the receive time, sends the answer to the packet's source address, and only
then hands the TCP pose to the camera worker, takes the newest vision observation from the
shared-memory handoff into the core (for the next cycle: the frame is fused by its capture time,
so 4 ms later changes nothing but its age, while taking it in costs ~0.2 ms of the answer when a
frame is new, measured with --timing-dump) and notes how long the answer took. Datagrams from a
source other than the session's robot (service.binding) are dropped before any of that. With
keep-warm on (``[rsi] keep_warm``), the answer's last act is to hand the packet (and the
observation taken in after it) to keep-warm, which sets the timer for the rehearsal before the
next one (service/keep_warm.py).
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import socket
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Protocol

import numpy as np

from fvs_rsi.logs import get_logger
from fvs_rsi.robot_address import format_robot
from fvs_rsi.service.binding import RobotBinding
from fvs_rsi.service.core import SESSION_GAP_S, ServiceCore
from fvs_rsi.service.cycle_timing import CycleTiming
from fvs_rsi.service.events import Reply
from fvs_rsi.service.keep_warm import KeepWarm
from fvs_rsi.vision.observation import HoleObservation

log = get_logger("fvs_rsi.service")

# Told of every answer sent: (receive time, s; the reply with its CycleEvent).
ReplyListener = Callable[[float, Reply], None]

# Asked for the RSI socket's receive buffer: a stalled loop (a long GC, a swapped-in page)
# finds every packet of the stall still queued, not dropped, and answers the newest. The
# kernel caps it at net.core.rmem_max (and doubles what it grants, for its bookkeeping).
RSI_RCVBUF_BYTES = 1 << 20


def enlarge_receive_buffer(transport: asyncio.BaseTransport, size: int) -> int | None:
    """Ask for SO_RCVBUF ``size`` on the transport's socket; the size the kernel granted
    (None: no socket to ask, e.g. a test transport)."""
    sock = transport.get_extra_info("socket")
    if sock is None:
        return None
    with contextlib.suppress(OSError):
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, size)
    return int(sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF))


class ObservationSource(Protocol):
    """What the protocol needs of the vision worker (fvs_rsi.vision.worker.VisionWorker)."""

    def poll(self) -> HoleObservation | None: ...  # never blocks

    def publish_tcp_pose(self, time_s: float, t_base_tcp: np.ndarray) -> None: ...


class RsiDatagramProtocol(asyncio.DatagramProtocol):
    def __init__(
        self,
        core: ServiceCore,
        vision: ObservationSource | None,
        allowed_robots: Iterable[str],
        listeners: Sequence[ReplyListener] = (),
        timing: CycleTiming | None = None,
        keep_warm: KeepWarm | None = None,
    ) -> None:
        self.core = core
        self.keep_warm = keep_warm
        self._timing = timing
        self._listeners = listeners  # the Service's list: subscribed later still count
        self.vision = vision
        self.binding = RobotBinding(allowed_robots, SESSION_GAP_S)
        self.transport: asyncio.DatagramTransport | None = None
        self.robot_addr: tuple[str, int] | None = None
        self.send_errors = 0
        self.vision_frames = 0
        self.answer_times_ns: list[int] = []  # this summary window's answer times
        self.last_packet_s: float | None = None
        # Resolved once the next answer has gone out (the runner's once-a-second work waits
        # for it, so it runs in the idle rest of a cycle instead of holding a packet up).
        self.answer_waiter: asyncio.Future[None] | None = None

    @property
    def dropped_not_allowed(self) -> int:
        return self.binding.dropped_not_allowed

    @property
    def dropped_not_owner(self) -> int:
        return self.binding.dropped_not_owner

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        # uvloop's UDPTransport has the DatagramTransport methods without subclassing it.
        self.transport = transport  # type: ignore[assignment]
        if self.keep_warm is not None:
            self._attach(self.keep_warm)

    def use_keep_warm(self, keep_warm: KeepWarm) -> None:
        """Keep-warm from the next answer on (the runner decides once the scheduler is set)."""
        if self.keep_warm is not None:
            self.keep_warm.close()
        self.keep_warm = keep_warm
        if self.transport is not None:
            self._attach(keep_warm)

    def _attach(self, keep_warm: KeepWarm) -> None:
        assert self.transport is not None
        sock = self.transport.get_extra_info("socket")
        if sock is not None:
            keep_warm.attach(asyncio.get_running_loop(), sock.fileno())

    def connection_lost(self, exc: Exception | None) -> None:
        if self.keep_warm is not None:
            self.keep_warm.close()

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        t0_ns = time.perf_counter_ns()
        now_s = time.monotonic()
        binding = self.binding
        if not binding.admit(addr[:2], now_s):
            if binding.warning_due(now_s):
                owner = binding.owner
                log.warning(
                    "datagram dropped: not the session's robot",
                    source=format_robot(addr[0], addr[1]),
                    robot=format_robot(*owner) if owner else None,
                    dropped_not_allowed=binding.dropped_not_allowed,
                    dropped_not_owner=binding.dropped_not_owner,
                )
            return
        vision = self.vision
        timing = self._timing
        core = self.core
        hard_stops = core.counters.hard_stops
        t_admitted_ns = time.perf_counter_ns() if timing is not None else 0
        # No garbage collection between the packet and its answer: one that falls due here
        # (100-400 µs each in 30 fps closed loops, the timing dump's gc spans) runs at the first
        # allocation after the answer is out instead, in the cycle's idle rest. Only a
        # collector that is on is held (an embedding program may have turned it off).
        held = gc.isenabled()
        if held:
            gc.disable()
        try:
            try:
                reply = core.on_datagram(data, now_s)
            except Exception as exc:  # an internal error: the one stop that does not ramp
                core.request_stop(f"internal error: {type(exc).__name__}", hard=True)
                reply = None
                log.error("internal error: hard stop", error=repr(exc)[:200])
            t_computed_ns = time.perf_counter_ns() if timing is not None else 0
            if core.last_packet_s == now_s:  # well-formed: this source is the session's robot
                binding.claim(addr[:2], now_s)
            if core.counters.hard_stops != hard_stops:
                log.error("hard stop: Stop = 1 without a ramp", reason=core.reason)
            if reply is None:
                return
            assert self.transport is not None
            self.transport.sendto(reply.payload, addr)
            t_sent_ns = time.perf_counter_ns()
        finally:
            if held:
                gc.enable()
        self.answer_times_ns.append(t_sent_ns - t0_ns)
        self.robot_addr = addr
        self.last_packet_s = now_s
        if vision is not None:
            t_base_tcp = reply.t_base_tcp  # (built from the reply's floats on each read)
            if t_base_tcp is not None:
                vision.publish_tcp_pose(now_s, t_base_tcp)
            obs = vision.poll()
            if obs is not None:
                self.vision_frames += 1
                core.on_observation(obs.capture_time_s, obs.found, obs.t_cam_hole, obs.quality)
        else:
            obs = None
        for listener in self._listeners:
            listener(now_s, reply)
        if timing is not None:
            timing.note(t0_ns, t_admitted_ns, t_computed_ns, t_sent_ns, time.perf_counter_ns())
        if self.keep_warm is not None:
            self.keep_warm.after_answer(data, now_s, obs)
        waiter = self.answer_waiter
        if waiter is not None and not waiter.done():
            waiter.set_result(None)

    def error_received(self, exc: Exception) -> None:
        # uvloop >= 0.21 reports a failed send here instead of closing the transport.
        self.send_errors += 1
