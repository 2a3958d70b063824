"""The robot side of the RSI contract, as a pure state machine (no sockets, no clock reads:
times come in as arguments, in seconds on any monotonic clock).

One cycle = one <Rob> packet with a new IPOC (ipoc_start + k·ipoc_step). The cycle is *open*
from its packet's send until the next send; it is *answered* when a valid <Sen> with exactly
its IPOC arrives while it is open, otherwise it is *late*. The edge drives it so:

    packet = robot.open_packet()          # cycle 0's packet; send it, then robot.sent(0, t)
    ... robot.on_datagram(data, t) for every answer that arrives ...
    robot.prepare()                       # shortly before the next send: have a packet ready
    result = robot.close_cycle()          # at the send deadline: judge the open cycle
    send(result.packet) or stop on result.halt

A matching answer is turned into the next packet at once (motion step + build) in
on_datagram, so that the send deadline finds the packet ready; prepare() builds the late-cycle
variant when nothing matched yet. An answer arriving between prepare() and close_cycle() still
replaces it.

Late cycles: Delay D (the count the ETHERNET Timeout is judged on: consecutive late cycles, or
all late cycles with timeout_mode "cumulative") goes up and is reported in the next packets; at
timeout_budget RSI stops with KSS29002 (RSITimeout). On a late cycle each RKorr component is 0
(HOLDON=0) or the last received value (HOLDON=1; with #RELATIVE this repeats the last
increment, and with #ABSOLUTE HOLDON=0 means a zero total offset, i.e. a jump back to the start
pose, which the speed monitors then catch, as on the real controller).

Rejected answers (never a crash) are counted by kind: malformed (any ProtocolError but the
two below, with the protocol's reason counted apart), missing_rkorr, non_finite, wrong_type
(Type is not SENTYPE), wrong_ipoc (an IPOC this robot never sent), stale_ipoc (an earlier
cycle's: it came too late), duplicate (a second answer to the same cycle), absurd (a value
beyond absurd_mm / absurd_deg).
"""

from __future__ import annotations

import math
from array import array
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

import numpy as np

from fvs_rsi.pose import matrix_to_pose
from fvs_rsi.protocol import (
    CartesianPose,
    ProtocolError,
    RobotFrame,
    SensorAnswer,
    build_rob,
    parse_sen,
)
from sim.robot_model import MotionFault, MotionState, RobotModel

TimeoutMode = Literal["consecutive", "cumulative"]
HaltKind = Literal["sensor_stop", "rsi_timeout", "motion_fault", "caller"]

# The typed elements a <Rob> can carry (IPOC is always added); the default SEND list.
TYPED_SEND = ("RIst", "RSol", "AIPos", "ASPos", "EIPos", "ESPos", "Delay")
DEFAULT_SEND = ("RIst", "RSol", "AIPos", "ASPos", "Delay")
_NO_EXTERNAL_AXES = (0.0,) * 6
_ZERO_RKORR = (0.0,) * 6

RSI_TIMEOUT_MESSAGE = "KSS29002 Signal flow (running): Object ETHERNET1 returns error RSITimeout"


@dataclass(frozen=True)
class RsiSetup:
    """What RSI_EthernetConfig.xml, the RSI diagram (ETHERNET, POSCORR) and RSI_ON fix."""

    sentype: str = "ImFree"
    send: tuple[str, ...] = DEFAULT_SEND  # typed SEND elements, a subset of TYPED_SEND
    # User SEND elements with fixed values: tag -> text, or tag -> {attribute: text}.
    send_extra: Mapping[str, Mapping[str, str] | str] = field(
        default_factory=lambda: MappingProxyType({})
    )
    holdon: tuple[bool, ...] = (False,) * 6  # per RKorr X Y Z A B C
    reads_stop: bool = True  # a Stop element is wired to a STOP object (ExitMoveCorr)
    cycle_s: float = 0.004  # #IPO_FAST; #IPO is 0.012
    ipoc_start: int = 1_000_000
    ipoc_step: int = 4
    timeout_budget: int = 100  # ETHERNET Timeout
    timeout_mode: TimeoutMode = "consecutive"
    precision: int = 4  # ETHERNET Precision
    max_datagram: int = 8192
    absurd_mm: float = 1000.0  # |RKorr X Y Z| beyond this is rejected as absurd
    absurd_deg: float = 180.0  # |RKorr A B C| beyond this is rejected as absurd

    def __post_init__(self) -> None:
        unknown = set(self.send) - set(TYPED_SEND)
        if unknown:
            raise ValueError(f"unknown SEND elements {sorted(unknown)}; known: {TYPED_SEND}")
        if len(self.holdon) != 6:
            raise ValueError("holdon needs one flag per RKorr component (6)")
        if self.timeout_budget < 1 or self.ipoc_step < 1 or self.cycle_s <= 0.0:
            raise ValueError("need timeout_budget >= 1, ipoc_step >= 1 and cycle_s > 0")


@dataclass(frozen=True, slots=True)
class Halt:
    kind: HaltKind
    reason: str


@dataclass(frozen=True, slots=True)
class CycleRecord:
    """A closed cycle: what its packet reported, and whether it was answered in time."""

    cycle: int
    t_s: float  # cycle · cycle_s, the robot's interpolation time
    ipoc: str
    state: MotionState
    late: bool


@dataclass(frozen=True, slots=True)
class CycleResult:
    record: CycleRecord
    packet: bytes | None  # the next cycle's packet, None when RSI stops
    halt: Halt | None


@dataclass(frozen=True, slots=True)
class _Next:
    """The next cycle, ready to commit: its motion (or why it cannot move) and packet."""

    rkorr: tuple[float, ...]
    outcome: MotionState | MotionFault | Halt
    packet: bytes | None


class RsiRobot:
    def __init__(self, setup: RsiSetup, model: RobotModel, state: MotionState) -> None:
        self.setup = setup
        self.model = model
        self._state = state
        self._cycle = 0
        self._ipoc = str(setup.ipoc_start)
        self._answer: SensorAnswer | None = None
        self._next: _Next | None = None
        self._sent_at: float | None = None
        self._last_rkorr: tuple[float, ...] = _ZERO_RKORR
        self._consecutive_late = 0
        # Counters (read by the summary).
        self.answered = 0
        self.late = 0
        self.max_consecutive_late = 0
        self.invalid: Counter[str] = Counter()
        self.protocol_errors: Counter[str] = Counter()
        self.clamped_trans_cycles = 0
        self.clamped_rot_cycles = 0
        self.max_step_m = 0.0
        self.max_step_deg = 0.0
        self.rtt_s = array("d")
        self._packet = self._build(state, self._ipoc, delay=0)

    # -- the open cycle ----------------------------------------------------------------------
    @property
    def cycle(self) -> int:
        return self._cycle

    @property
    def ipoc(self) -> str:
        return self._ipoc

    @property
    def state(self) -> MotionState:
        return self._state

    @property
    def delay(self) -> int:
        """The late count the ETHERNET Timeout is judged on (reported as Delay D)."""
        return self._consecutive_late if self.setup.timeout_mode == "consecutive" else self.late

    def open_packet(self) -> bytes:
        return self._packet

    def sent(self, cycle: int, now_s: float) -> None:
        """The packet of `cycle` left at now_s (for the round-trip time)."""
        if cycle == self._cycle:
            self._sent_at = now_s

    # -- answers -----------------------------------------------------------------------------
    def on_datagram(self, data: bytes, now_s: float) -> None:
        """One datagram from the sensor: a matching answer is kept, anything else counted."""
        try:
            answer = parse_sen(data, self.setup.max_datagram)
        except ProtocolError as err:
            self.protocol_errors[err.reason] += 1
            if err.reason == "missing RKorr":
                self.invalid["missing_rkorr"] += 1
            elif err.reason == "non-finite value":
                self.invalid["non_finite"] += 1
            else:
                self.invalid["malformed"] += 1
            return
        kind = self._reject(answer)
        if kind is not None:
            self.invalid[kind] += 1
            return
        self._answer = answer
        if self._sent_at is not None:
            self.rtt_s.append(now_s - self._sent_at)
        self._next = self._prepare(answer)

    def _reject(self, answer: SensorAnswer) -> str | None:
        if answer.sen_type != self.setup.sentype:
            return "wrong_type"
        if answer.ipoc != self._ipoc:
            return "stale_ipoc" if self._is_earlier_ipoc(answer.ipoc) else "wrong_ipoc"
        k = answer.rkorr
        values = k.as_tuple()
        if not all(math.isfinite(v) for v in values):
            return "non_finite"
        limit_mm, limit_deg = self.setup.absurd_mm, self.setup.absurd_deg
        if (
            max(abs(k.x_mm), abs(k.y_mm), abs(k.z_mm)) > limit_mm
            or max(abs(k.a_deg), abs(k.b_deg), abs(k.c_deg)) > limit_deg
        ):
            return "absurd"
        if self._answer is not None:
            return "duplicate"
        return None

    def _is_earlier_ipoc(self, text: str) -> bool:
        if not text.isdigit():
            return False
        offset = int(text) - self.setup.ipoc_start
        step = self.setup.ipoc_step
        return 0 <= offset < self._cycle * step and offset % step == 0

    # -- closing the cycle -------------------------------------------------------------------
    def prepare(self) -> None:
        """Have the next packet ready for the send deadline (the late variant if unanswered)."""
        if self._next is None:
            self._next = self._prepare(None)

    def close_cycle(self) -> CycleResult:
        """Judge the open cycle (answered or late), commit the next state, open the next cycle."""
        setup = self.setup
        answered = self._answer is not None
        record = CycleRecord(
            cycle=self._cycle,
            t_s=self._cycle * setup.cycle_s,
            ipoc=self._ipoc,
            state=self._state,
            late=not answered,
        )
        if answered:
            self.answered += 1
            self._consecutive_late = 0
        else:
            self.late += 1
            self._consecutive_late += 1
            self.max_consecutive_late = max(self.max_consecutive_late, self._consecutive_late)
            if self.delay >= setup.timeout_budget:
                how = "in a row" if setup.timeout_mode == "consecutive" else "in all"
                reason = (
                    f"{RSI_TIMEOUT_MESSAGE} ({self.delay} late answers {how}, ETHERNET "
                    f"Timeout {setup.timeout_budget})"
                )
                return CycleResult(record, None, Halt("rsi_timeout", reason))
        nxt = self._next if self._next is not None else self._prepare(self._answer)
        self._next = None
        self._answer = None
        self._sent_at = None
        outcome = nxt.outcome
        if isinstance(outcome, Halt):
            return CycleResult(record, None, outcome)
        if isinstance(outcome, MotionFault):
            halt = Halt("motion_fault", f"RSI stopped: {outcome.message}")
            return CycleResult(record, None, halt)
        if answered:
            self._last_rkorr = nxt.rkorr
        self._commit(outcome)
        assert nxt.packet is not None  # a packet is built for every cycle that moves on
        self._packet = nxt.packet
        return CycleResult(record, nxt.packet, None)

    def _commit(self, state: MotionState) -> None:
        self._state = state
        self._cycle += 1
        self._ipoc = str(self.setup.ipoc_start + self._cycle * self.setup.ipoc_step)
        self.clamped_trans_cycles += state.clamped_trans
        self.clamped_rot_cycles += state.clamped_rot
        self.max_step_m = max(self.max_step_m, state.step_m)
        self.max_step_deg = max(self.max_step_deg, state.step_deg)

    def _prepare(self, answer: SensorAnswer | None) -> _Next:
        setup = self.setup
        if answer is not None and answer.stop and setup.reads_stop:
            said = f": {answer.estr}" if answer.estr else ""
            reason = f"Stop=1 from the sensor (STOP object, ExitMoveCorr){said}"
            return _Next(_ZERO_RKORR, Halt("sensor_stop", reason), None)
        rkorr: tuple[float, ...]
        if answer is not None:
            rkorr = answer.rkorr.as_tuple()
            # Answered: a consecutive count starts again, a cumulative one stays.
            delay = 0 if setup.timeout_mode == "consecutive" else self.late
        else:
            rkorr = tuple(
                last if hold else 0.0
                for last, hold in zip(self._last_rkorr, setup.holdon, strict=True)
            )
            delay = self.delay + 1
        dp_m = (rkorr[0] * 1e-3, rkorr[1] * 1e-3, rkorr[2] * 1e-3)
        outcome = self.model.step(self._state, dp_m, rkorr[3:], setup.cycle_s)
        if isinstance(outcome, MotionFault):
            return _Next(rkorr, outcome, None)
        ipoc = str(setup.ipoc_start + (self._cycle + 1) * setup.ipoc_step)
        return _Next(rkorr, outcome, self._build(outcome, ipoc, delay))

    def _build(self, state: MotionState, ipoc: str, delay: int) -> bytes:
        send = self.setup.send
        return build_rob(
            RobotFrame(
                ipoc=ipoc,
                rob_type="KUKA",
                rist=wire_pose(state.t_act) if "RIst" in send else None,
                rsol=wire_pose(state.t_cmd) if "RSol" in send else None,
                aipos=state.axes_act_deg if "AIPos" in send else None,
                asipos=state.axes_cmd_deg if "ASPos" in send else None,
                eipos=_NO_EXTERNAL_AXES if "EIPos" in send else None,
                espos=_NO_EXTERNAL_AXES if "ESPos" in send else None,
                delay=delay if "Delay" in send else None,
                extra=self.setup.send_extra,
            ),
            self.setup.precision,
        )


def wire_pose(t_base_tcp: np.ndarray) -> CartesianPose:
    """A TCP pose (metres) as RIst/RSol carry it: mm and KUKA A B C degrees."""
    x, y, z, a, b, c = matrix_to_pose(t_base_tcp)
    # + 0.0 turns a -0.0 from atan2 into 0.0 (it would print as "-0.0000").
    return CartesianPose(x * 1e3 + 0.0, y * 1e3 + 0.0, z * 1e3 + 0.0, a + 0.0, b + 0.0, c + 0.0)
