"""The emulated KR 120 on UDP: an asyncio (uvloop) edge around the pure RSI robot.

It sends <Rob Type="KUKA"> to the sensor on absolute deadlines t0 + k·cycle (4 ms, or 12 ms
for #IPO), whatever the sensor does, and feeds every datagram that comes back to
sim.rsi_robot.RsiRobot, which matches answers by IPOC, counts late cycles and rejected answers,
moves the robot model and builds the next packet. The timing: see sim.send_clock. Faults
(sim.faults) act here, between the socket and the pure core.

In-process use (tests, the demo):

    emu = Emulator(EmulatorConfig(cycles=500), ("127.0.0.1", sensor_port))
    host, port = emu.bind()              # the robot's own address (port 0 -> ephemeral)
    summary = await emu.run()            # emu.stop() from elsewhere ends it cleanly

or `await run_emulator(cfg, sensor_addr)`. The socket is the emulator's own non-blocking UDP
socket, read by the loop's reader callback while the loop sleeps and polled directly during
the last stretch before each send, so an answer that arrives a few microseconds before the
deadline still counts, as it would on the controller.
"""

from __future__ import annotations

import asyncio
import errno
import gc
import heapq
import ipaddress
import socket
from array import array
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from time import perf_counter

from fvs_rsi.realtime import realtime_priority
from fvs_rsi.stats import summary_us
from sim.faults import FaultConfig, FaultPlan
from sim.robot_model import RobotConfig, RobotModel
from sim.rsi_robot import Halt, RsiRobot, RsiSetup, wire_pose
from sim.send_clock import coarse_wait, fine_wait
from sim.summary import EmulatorSummary, exit_code_for
from sim.trajectory import TrajectoryWriter

_RECV_BYTES = 65536


@dataclass(frozen=True)
class EmulatorConfig:
    rsi: RsiSetup = field(default_factory=RsiSetup)
    robot: RobotConfig = field(default_factory=RobotConfig)
    faults: FaultConfig = field(default_factory=FaultConfig)
    bind: tuple[str, int] = ("127.0.0.1", 0)  # the robot's own address
    cycles: int | None = None  # run this many cycles; None: until stop() or a halt
    trajectory_path: Path | None = None
    start_delay_s: float = 0.02  # from run() to the first send
    coarse_margin_s: float = 0.002  # the loop sleeps until this long before a deadline
    spin_s: float = 0.001  # the last stretch is a busy spin (VM wake-ups run ~0.1-0.7 ms late)
    realtime_priority: int = 0  # SCHED_FIFO priority for the run (0: off)
    # gc.freeze() for the run (gc.unfreeze() after): no multi-ms full collections. It is
    # process-wide, so it is for a process that is the emulator (the CLI, the benchmark).
    freeze_gc: bool = False


class Emulator:
    def __init__(self, cfg: EmulatorConfig, sensor_addr: tuple[str, int]) -> None:
        """Raises sim.robot_model.StartError when the start pose cannot be taken."""
        self.cfg = cfg
        self.sensor_addr = sensor_addr
        model = RobotModel(cfg.robot)
        self.robot = RsiRobot(cfg.rsi, model, model.start())
        self._faults = FaultPlan(cfg.faults)
        self._sock: socket.socket | None = None
        self._stop_reason: str | None = None
        self._ran = False
        self._delayed: list[tuple[float, int, bytes]] = []
        self._delayed_seq = 0
        self._held: bytes | None = None  # a packet held back by the reorder fault
        self._jitter_s = array("d")
        self.socket_errors: Counter[str] = Counter()
        self.notes: list[str] = []  # one-line remarks for the operator (e.g. RT not set)

    def bind(self) -> tuple[str, int]:
        """Open and bind the robot's UDP socket; returns its (host, port)."""
        if self._sock is None:
            host = self.cfg.bind[0]
            family = socket.AF_INET6 if ipaddress.ip_address(host).version == 6 else socket.AF_INET
            sock = socket.socket(family, socket.SOCK_DGRAM)
            try:
                sock.bind(self.cfg.bind)
                sock.setblocking(False)
            except OSError:
                sock.close()
                raise
            self._sock = sock
        return self.local_address

    @property
    def local_address(self) -> tuple[str, int]:
        if self._sock is None:
            raise RuntimeError("bind() first")
        host, port = self._sock.getsockname()[:2]
        return host, port

    def stop(self, reason: str = "stopped by the caller") -> None:
        """End the run at the next send deadline (the summary says stopped, kind "caller")."""
        if self._stop_reason is None:
            self._stop_reason = reason

    async def run(self) -> EmulatorSummary:
        """Run the cycles until cfg.cycles, a halt or stop(). An Emulator runs once."""
        if self._ran:
            raise RuntimeError("an Emulator runs once; make a new one")
        self._ran = True
        self.bind()
        assert self._sock is not None
        loop = asyncio.get_running_loop()
        fd = self._sock.fileno()
        halt: Halt | None = None
        writer: TrajectoryWriter | None = None
        try:
            if self.cfg.trajectory_path is not None:
                writer = TrajectoryWriter(self.cfg.trajectory_path)
            if self.cfg.freeze_gc:
                gc.collect()
                gc.freeze()
            loop.add_reader(fd, self._drain)
            with realtime_priority(self.cfg.realtime_priority) as refused:
                if refused:
                    self.notes.append(refused)
                halt = await self._cycles(fd, writer)
        finally:
            loop.remove_reader(fd)
            self._sock.close()
            if self.cfg.freeze_gc:
                gc.unfreeze()
            if writer is not None:
                writer.close()
        return self._summary(halt)

    async def _cycles(self, fd: int, writer: TrajectoryWriter | None) -> Halt | None:
        cfg, robot = self.cfg, self.robot
        cycle_s = cfg.rsi.cycle_s
        t0 = perf_counter() + cfg.start_delay_s
        k = 0
        packet = robot.open_packet()
        while True:
            deadline = t0 + k * cycle_s
            target = deadline + self._faults.send_offset_s()
            await coarse_wait(target, cfg.coarse_margin_s)
            if k > 0:
                robot.prepare()
            fine_wait(target, fd, self._drain, cfg.spin_s)
            record, halt = None, None
            if k > 0:
                result = robot.close_cycle()
                record, halt = result.record, result.halt
                packet = result.packet or packet
            if halt is None and self._stop_reason is not None:
                halt = Halt("caller", self._stop_reason)
            finished = halt is not None or (cfg.cycles is not None and k >= cfg.cycles)
            if not finished:
                sent_at = self._send(k, packet)
                self._jitter_s.append(sent_at - deadline)
            if writer is not None and record is not None:
                writer.write(record)
            if finished:
                return halt
            k += 1

    def _send(self, cycle: int, packet: bytes) -> float:
        """Send (or, by the faults, not) this cycle's packet; returns the send moment."""
        action = self._faults.outbound(cycle)
        now = perf_counter()
        if action == "drop":
            return now
        if action == "reorder":
            self._flush_held()
            self._held = packet
            return now
        self.robot.sent(cycle, now)
        self._sendto(packet)
        if action == "duplicate":
            self._sendto(packet)
        self._flush_held()
        return now

    def _flush_held(self) -> None:
        if self._held is not None:
            self._sendto(self._held)
            self._held = None

    def _sendto(self, packet: bytes) -> None:
        assert self._sock is not None
        try:
            self._sock.sendto(packet, self.sensor_addr)
        except OSError as exc:  # no buffer space, ICMP unreachable reported here, ...
            self.socket_errors[_errno_name(exc)] += 1

    def _drain(self) -> None:
        """Read every datagram waiting on the socket (loop callback and fine-wait poll)."""
        sock = self._sock
        if sock is None or sock.fileno() < 0:
            return
        while True:
            try:
                data = sock.recv(_RECV_BYTES)
            except BlockingIOError:
                break
            except OSError as exc:  # e.g. ECONNREFUSED from an earlier send's ICMP
                self.socket_errors[_errno_name(exc)] += 1
                break
            now = perf_counter()
            delay = self._faults.inbound(self.robot.cycle)
            if delay is None:
                continue
            if delay > 0.0:
                self._hold_answer(now + delay, data)
            else:
                self.robot.on_datagram(data, now)
        self._deliver_due()

    def _hold_answer(self, due: float, data: bytes) -> None:
        self._delayed_seq += 1
        heapq.heappush(self._delayed, (due, self._delayed_seq, data))
        asyncio.get_running_loop().call_later(max(0.0, due - perf_counter()), self._deliver_due)

    def _deliver_due(self) -> None:
        now = perf_counter()
        while self._delayed and self._delayed[0][0] <= now:
            _, _, data = heapq.heappop(self._delayed)
            self.robot.on_datagram(data, now)

    def _summary(self, halt: Halt | None) -> EmulatorSummary:
        robot, cfg = self.robot, self.cfg
        state = robot.state
        return EmulatorSummary(
            cycles=robot.answered + robot.late,
            answered=robot.answered,
            late=robot.late,
            max_consecutive_late=robot.max_consecutive_late,
            invalid=dict(sorted(robot.invalid.items())),
            protocol_errors=dict(sorted(robot.protocol_errors.items())),
            stopped=halt is not None,
            stop_kind=halt.kind if halt else None,
            stop_reason=halt.reason if halt else None,
            exit_code=exit_code_for(halt.kind if halt else None),
            rtt_us=summary_us(robot.rtt_s),
            send_jitter_us=summary_us(self._jitter_s, (50.0, 99.0)),
            final_pose=_rounded(wire_pose(state.t_act).as_tuple()),
            final_commanded_pose=_rounded(wire_pose(state.t_cmd).as_tuple()),
            final_axes=_rounded(state.axes_act_deg),
            final_commanded_axes=_rounded(state.axes_cmd_deg),
            max_step_mm=round(robot.max_step_m * 1e3, 4),
            max_step_deg=round(robot.max_step_deg, 4),
            poscorr_clamped_cycles={
                "translation": robot.clamped_trans_cycles,
                "rotation": robot.clamped_rot_cycles,
            },
            faults=dict(self._faults.counts),
            socket_errors=dict(self.socket_errors),
            setup={
                "cycle_ms": cfg.rsi.cycle_s * 1e3,
                "ipoc_start": cfg.rsi.ipoc_start,
                "ipoc_step": cfg.rsi.ipoc_step,
                "timeout_budget": cfg.rsi.timeout_budget,
                "timeout_mode": cfg.rsi.timeout_mode,
                "sentype": cfg.rsi.sentype,
                "mode": cfg.robot.poscorr.mode,
                "frame": cfg.robot.poscorr.frame,
                "limits": robot.model.describe(),
                "faults": cfg.faults.describe(),
                "notes": list(self.notes),
            },
        )


async def run_emulator(
    cfg: EmulatorConfig,
    sensor_addr: tuple[str, int],
    on_bound: Callable[[Emulator], None] | None = None,
) -> EmulatorSummary:
    """Bind, tell on_bound (e.g. to read emu.local_address or keep emu to stop it), run."""
    emu = Emulator(cfg, sensor_addr)
    emu.bind()
    if on_bound is not None:
        on_bound(emu)
    return await emu.run()


def _errno_name(exc: OSError) -> str:
    return errno.errorcode.get(exc.errno or 0, type(exc).__name__)


def _rounded(values: tuple[float, ...]) -> list[float]:
    return [round(float(v), 4) for v in values]
