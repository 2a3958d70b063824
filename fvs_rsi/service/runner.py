"""The running service: socket, vision worker, realtime set-up, the once-a-second summary.

Start-up order matters for the 4 ms loop: the camera worker process is started first (its
start-up is heavy and must not inherit realtime priority), then the socket is bound, then the
heap is collected once and frozen (``gc.freeze``: a full collection of a numpy/lxml/pydantic
heap would stall the loop for many cycles, a frozen one costs nearly nothing; figures in
docs/service.md), and only then is SCHED_FIFO requested (with RESET_ON_FORK, so a restarted
worker comes back as an ordinary process).

Shutdown (SIGINT/SIGTERM, or ``stop()``): the core answers zero corrections with Stop = 1 for
``[safety] stop_cycles`` cycles, so the robot leaves RSI_MOVECORR cleanly, then everything
closes within a bounded wait.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import os
import signal
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fvs_rsi.config import ANY_ROBOT, Settings
from fvs_rsi.control.supervisor import State
from fvs_rsi.logs import get_logger
from fvs_rsi.realtime import cpu_affinity, realtime_priority, running_sched_fifo
from fvs_rsi.service.core import SESSION_GAP_S, ServiceCore
from fvs_rsi.service.cycle_timing import CycleTiming
from fvs_rsi.service.events import RecordSink
from fvs_rsi.service.keep_warm import KeepWarm, keep_warm_for, keep_warm_wanted
from fvs_rsi.service.publisher import TelemetryPublisher
from fvs_rsi.service.safety_checks import simulated_with_real_robot
from fvs_rsi.service.status_file import StatusFile
from fvs_rsi.service.telemetry import TelemetryWriter
from fvs_rsi.service.udp import (
    RSI_RCVBUF_BYTES,
    ReplyListener,
    RsiDatagramProtocol,
    enlarge_receive_buffer,
)
from fvs_rsi.stats import summary_us

log = get_logger("fvs_rsi.service")

SUMMARY_PERIOD_S = 1.0
SIMULATED_CAMERA_WARNING = (
    "SIMULATED CAMERA serving a non-loopback robot "
    "([vision] simulated_camera_with_real_robot = true)"
)
# A restarted worker is given this long to come up before the next restart attempt.
WORKER_RESTART_BACKOFF_S = 2.0


@dataclass(slots=True)
class GcWatch:
    """Counts garbage collections and their longest pause (gc.callbacks)."""

    collections: int = 0
    max_pause_us: float = 0.0
    _t0_ns: int = 0
    timing: CycleTiming | None = None  # also noted there as spans (serve --timing-dump)

    def __call__(self, phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            self._t0_ns = time.perf_counter_ns()
        else:
            end_ns = time.perf_counter_ns()
            self.collections += 1
            self.max_pause_us = max(self.max_pause_us, (end_ns - self._t0_ns) / 1e3)
            if self.timing is not None:
                self.timing.span("gc", self._t0_ns, end_ns)


class Service:
    """``fvs-rsi serve``: construct, then ``await run()``; ``stop()`` asks it to end.

    ``record_path``: per-cycle telemetry CSV; ``records``: or keep the CycleRecords in this
    sink instead (e.g. a bounded deque, for a program judging the run); ``publisher``: the
    MCAP recording and live view (publisher.py; it passes the records on to ``records``).
    ``subscribe`` adds a callback ``(now_s, reply)`` run after each answer is sent.
    ``timing_dump``: keep each packet's timestamps and what else ran (cycle_timing.py), written
    there as CSV when the service ends.
    """

    def __init__(
        self,
        settings: Settings,
        vision: Any | None = None,
        record_path: Path | None = None,
        records: RecordSink | None = None,
        status: StatusFile | None = None,
        publisher: TelemetryPublisher | None = None,
        timing_dump: Path | None = None,
    ) -> None:
        self.settings = settings
        self.timing_dump = timing_dump
        self.timing = CycleTiming(cycle_s=settings.control.cycle_s) if timing_dump else None
        self.telemetry = TelemetryWriter(record_path) if record_path is not None else None
        if self.telemetry is not None:
            records = self.telemetry.buffer
        self.publisher = publisher
        if publisher is not None:  # the MCAP recording / live view: it forwards to ``records``
            publisher.forward = records
            records = publisher.records
        self.core = ServiceCore(settings, records=records)
        self.keep_warm: KeepWarm | None = None  # decided in run(), once the scheduler is set
        self.vision = vision
        self.listeners: list[ReplyListener] = []
        self.status = status
        self.protocol: RsiDatagramProtocol | None = None
        self.local_addr: tuple[str, int] | None = None
        if publisher is not None:
            self.listeners.append(publisher.on_reply)
            publisher.timing = self.timing
        self.ready = asyncio.Event()
        self._stop = asyncio.Event()
        self.gc_watch = GcWatch(timing=self.timing)
        self.answer_times_ns: deque[int] = deque(maxlen=1_000_000)
        self.worker_restarts = 0
        # Said in every summary line: a simulated camera may be steering a real robot.
        self._warning: dict[str, str] = (
            {"warning": SIMULATED_CAMERA_WARNING}
            if simulated_with_real_robot(settings, vision is not None)
            else {}
        )

    def stop(self) -> None:
        self._stop.set()

    def subscribe(self, listener: ReplyListener) -> None:
        """Call ``listener(now_s, reply)`` after each answer (on the packet path: keep it
        short, no I/O)."""
        self.listeners.append(listener)

    async def run(self) -> int:
        loop = asyncio.get_running_loop()
        rsi = self.settings.rsi
        # The port first: a port that cannot be had must not leave a camera worker behind.
        try:
            transport, protocol = await loop.create_datagram_endpoint(
                lambda: RsiDatagramProtocol(
                    self.core,
                    self.vision,
                    [robot for robot in rsi.allowed_robots if robot != ANY_ROBOT],
                    self.listeners,
                    self.timing,
                ),
                local_addr=(rsi.host, rsi.port),
            )
        except OSError as exc:  # uvloop says "could not bind"; the errno is in the cause
            reason = getattr(exc.__cause__, "strerror", None) or exc.strerror or str(exc)
            raise OSError(f"cannot serve on {rsi.host}:{rsi.port}: {reason}") from None
        if self.vision is not None:
            self.vision.start()
        rcvbuf = enlarge_receive_buffer(transport, RSI_RCVBUF_BYTES)
        self.protocol = protocol
        self.local_addr = transport.get_extra_info("sockname")[:2]
        pump = None
        if self.publisher is not None:
            self.publisher.attach(
                lambda: self.core.session_counters.last_delay,
                lambda: protocol.answer_times_ns[-1],  # the listener runs right after it
                self.vision,
            )
            pump = asyncio.create_task(self.publisher.run())
        for sig in (signal.SIGINT, signal.SIGTERM):
            with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
                loop.add_signal_handler(sig, self._stop.set)
        # Built before the heap is frozen (its shadow core then stays out of every collection),
        # run only if the scheduler below says so.
        warm_core = keep_warm_for(self.settings) if rsi.keep_warm != "off" else None
        gc.collect()
        gc.freeze()
        gc.callbacks.append(self.gc_watch)
        cpus = len(os.sched_getaffinity(0))  # the process tree's, before the service is pinned
        with contextlib.ExitStack() as realtime:
            affinity_problem = realtime.enter_context(cpu_affinity(rsi.cpu_affinity))
            fifo_problem = realtime.enter_context(realtime_priority(rsi.realtime_priority))
            warm, warm_why = keep_warm_wanted(rsi, running_sched_fifo(), cpus)
            if warm and warm_core is not None:
                self.keep_warm = warm_core
                protocol.use_keep_warm(warm_core)
            log.info(
                "serving",
                address=f"{self.local_addr[0]}:{self.local_addr[1]}",
                sentype=rsi.sentype,
                correction_frame=rsi.correction_frame,
                vision=self.settings.vision.source if self.vision is not None else None,
                fusion=self.settings.vision.fusion,
                cpu_affinity=sorted(os.sched_getaffinity(0)),
                sched_fifo=rsi.realtime_priority
                if rsi.realtime_priority and not fifo_problem
                else 0,
                realtime_problems=[p for p in (affinity_problem, fifo_problem) if p] or None,
                rcvbuf_bytes=rcvbuf,
                keep_warm_us=[rsi.keep_warm_lead_us, rsi.keep_warm_spin_cap_us] if warm else None,
                keep_warm=warm_why,
            )
            return await self._serve(loop, transport, pump)

    async def _serve(
        self,
        loop: asyncio.AbstractEventLoop,
        transport: asyncio.BaseTransport,
        pump: asyncio.Task[None] | None = None,
    ) -> int:
        """Serve until stopped, then let the robot go and close everything, in that order."""
        self.ready.set()
        try:
            await self._supervise_until_stopped()
            await self._stop_robot()
        finally:
            for sig in (signal.SIGINT, signal.SIGTERM):
                with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
                    loop.remove_signal_handler(sig)
            transport.close()
            with contextlib.suppress(ValueError):
                gc.callbacks.remove(self.gc_watch)
            gc.unfreeze()
            if self.vision is not None:
                await loop.run_in_executor(None, self.vision.stop)
            if pump is not None and self.publisher is not None:
                pump.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await pump
                self.publisher.close()  # its last records go on to the CSV: close that after
            if self.telemetry is not None:
                self.telemetry.close()
        log.info("stopped", **self.totals())
        self._dump_timing()
        return 0

    def _timed(self, kind: str) -> contextlib.AbstractContextManager[None]:
        return self.timing.timed(kind) if self.timing is not None else contextlib.nullcontext()

    def _dump_timing(self) -> None:
        if self.timing is None or self.timing_dump is None:
            return
        try:
            late = self.timing.dump(self.timing_dump)
        except OSError as exc:
            log.error("timing dump not written", file=str(self.timing_dump), error=str(exc))
            return
        log.info("timing dump", file=str(self.timing_dump), packets=self.timing.packets, late=late)

    async def _supervise_until_stopped(self) -> None:
        loop = asyncio.get_running_loop()
        last_restart_s = -WORKER_RESTART_BACKOFF_S
        while not self._stop.is_set():
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._stop.wait(), SUMMARY_PERIOD_S)
            now_s = time.monotonic()
            if (
                self.vision is not None
                and not self.vision.alive
                and now_s - last_restart_s >= WORKER_RESTART_BACKOFF_S
            ):
                # The supervisor is already ramping down (the pose goes stale); bring the
                # camera back so the servo can resume.
                log.warning("vision worker died; restarting it", restarts=self.worker_restarts)
                # Off the loop's thread: spawning waits for the new interpreter whenever the
                # worker's arguments outgrow the pipe (4-12 ms at best, 0.67 s measured with an
                # 8 MB camera description; tests/service/test_worker_stall.py), and the robot
                # is answered all the while.
                self.worker_restarts += 1
                last_restart_s = now_s
                await loop.run_in_executor(None, self.vision.restart)
            await self._after_next_answer()
            with self._timed("flush"):
                if self.telemetry is not None:
                    self.telemetry.flush()
            with self._timed("summary"):
                self._log_summary()

    async def _after_next_answer(self) -> None:
        """Wait (two cycles at most) until the next answer has gone out: the summary and the
        flush (≈ 0.5 ms under load, measured with --timing-dump) then run in the rest of the
        robot's cycle, not while its next packet waits."""
        protocol = self.protocol
        if protocol is None or self._stop.is_set():
            return
        waiter = asyncio.get_running_loop().create_future()
        protocol.answer_waiter = waiter
        try:
            await asyncio.wait_for(waiter, 2 * self.settings.control.cycle_s)
        except TimeoutError:
            pass  # no robot talking: nothing to hold up
        finally:
            protocol.answer_waiter = None

    async def _stop_robot(self) -> None:
        """Answer Stop = 1 for the configured cycles, if a robot is talking at all."""
        protocol = self.protocol
        assert protocol is not None
        self.core.request_stop("fvs-rsi shutting down")
        last_s = protocol.last_packet_s
        if last_s is None or time.monotonic() - last_s > SESSION_GAP_S:  # no robot in session
            return
        cycles = self.settings.safety.stop_cycles
        deadline = time.monotonic() + cycles * self.settings.control.cycle_s * 4 + 0.5
        while self.core.state is not State.STOPPED and time.monotonic() < deadline:
            await asyncio.sleep(self.settings.control.cycle_s)

    def _log_summary(self) -> None:
        fields = self.summary_fields()
        log.info("summary", **fields)
        if self.status is not None:
            # A write that fails leaves the file stale: that is the (unhealthy) signal; the
            # robot is served on regardless.
            with contextlib.suppress(OSError):
                self.status.write(self.status_fields(fields))

    def status_fields(self, fields: dict[str, Any]) -> dict[str, Any]:
        """The status file's object from a summary's ``fields``: cycles, state, robot delay, why
        the supervisor is not tracking and, with the insertion task on, its phase and why it
        ended early (the operator's answer to "why did the cell stop?")."""
        status = {
            "cycles": fields["cycles"],
            "state": fields["state"],
            "delay": fields["robot_delay"],
            "reason": fields["reason"],
        }
        if (ins := self.core.insertion) is not None:
            status["insertion"] = ins.phase.value
            status["insertion_reason"] = ins.machine.reason or ins.machine.hard_fault
        return status

    def summary_fields(self) -> dict[str, Any]:
        """One summary line: this window's answer times (taken out of the window) and state."""
        p = self.protocol
        assert p is not None
        window = p.answer_times_ns
        p.answer_times_ns = []
        self.answer_times_ns.extend(window)
        c = self.core.counters
        s = self.core.session_counters
        return dict(
            packets=len(window),
            cycles=c.cycles,
            robot_delay=s.last_delay,
            answer_us=summary_us(np.asarray(window, dtype=float) * 1e-9, (50.0, 99.0)),
            vision_frames=p.vision_frames,
            vision_age_s=_round(self.core.last_vision_age_s, 3),
            error_norm_mm=_round(
                self.core.last_error_norm * 1e3 if self.core.last_error_norm is not None else None,
                3,
            ),
            state=self.core.state.value,
            reason=self.core.reason,
            gc_max_pause_us=round(self.gc_watch.max_pause_us, 1),
            **({"insertion": ins.phase.value} if (ins := self.core.insertion) else {}),
            **self._warning,
        )

    def totals(self) -> dict[str, Any]:
        p = self.protocol
        c = self.core.counters
        s = self.core.session_counters
        allt = list(self.answer_times_ns) + (p.answer_times_ns if p is not None else [])
        return {
            "cycles": c.cycles,
            "zero_answers": c.zero_answers,
            "unanswerable": c.unanswerable,
            "vetoed": c.vetoed,
            "sessions": c.sessions,
            "envelope_stops": c.envelope_stops,
            "hard_stops": c.hard_stops,
            "implausible_rist": c.implausible_rist,
            "new_holes": c.new_holes,
            "discounted": c.discounted,
            "ipoc_jumps": s.jumps,
            "max_step_mm": round(c.max_step_mm, 6),
            "max_step_deg": round(c.max_step_deg, 6),
            "packets": s.packets,
            "duplicates": s.duplicates,
            "stale": s.stale,
            "parse_errors": s.parse_errors,
            "robot_max_delay": s.max_delay,
            "dropped_not_allowed": p.dropped_not_allowed if p is not None else 0,
            "dropped_not_owner": p.dropped_not_owner if p is not None else 0,
            "send_errors": p.send_errors if p is not None else 0,
            "vision_frames": p.vision_frames if p is not None else 0,
            "vision": self.core.vision_counts,
            "worker_restarts": self.worker_restarts,
            "answer_us": summary_us(np.asarray(allt, dtype=float) * 1e-9),
            "gc_collections": self.gc_watch.collections,
            "gc_max_pause_us": round(self.gc_watch.max_pause_us, 1),
            "telemetry": self.publisher.totals() if self.publisher is not None else None,
            "keep_warm": self.keep_warm.totals() if self.keep_warm is not None else None,
        }


def _round(v: float | None, nd: int) -> float | None:
    return None if v is None else round(v, nd)
