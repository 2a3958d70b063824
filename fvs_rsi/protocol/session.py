"""Following the robot's IPOC sequence: pure counters, no clock, no sockets.

The robot sends one <Rob> per interpolation cycle (4 ms with #IPO_FAST) whatever the sensor
does, each with a new IPOC: plain ASCII digits (the parser refuses anything else), a counter in
milliseconds on a KR C4 (+4 per 4 ms cycle, +12 per 12 ms one) and +1 per packet on some
simulators; never faster than one unit per millisecond. The facts used are order, equality and
that bound:

- NEW: an IPOC after the newest one seen, by at most ``window`` units plus the milliseconds
  elapsed since (when the caller gives receive times): the packet to answer.
- DUPLICATE: the same value again (a repeated datagram).
- STALE: at most ``window`` units older than the newest one seen: a reordered datagram whose
  cycle is over; the robot no longer matches an answer to it.
- JUMP: anything farther, ahead or back (junk, a forged packet, a first IPOC far ahead of the
  robot's). It starts nothing and stalls nothing: the newest IPOC stays where it was, so the
  robot's next packet is still NEW (counted in ``jumps``). Only when the next packet continues
  from the jumped value (a robot that restarted RSI, RSI_OFF / RSI_ON, counting from elsewhere)
  is the new sequence taken (NEW, counted in ``restarts``): one cycle late, never 100 stale ones.

The robot's Delay D (its count of late answers) is tracked: ``last_delay``, ``max_delay`` and
``delay_rises`` (how many packets showed a higher D than the one before).

Packets that never arrived are counted too: the IPOC's step per cycle is learnt as the smallest
forward step seen, and a NEW IPOC further ahead than that (but within ``restart_window``)
skipped ``missed`` cycles (lost, or reordered and still to come). Each such cycle went
unanswered on the robot's side.

``plausible_next(ipoc)`` tells, without counting anything, whether an IPOC would be NEW: the
core uses it to pick the robot's own IPOC out of an ambiguous datagram.

What the last datagram showed is kept as two facts for the caller: ``robot_missed_answers``
(its Delay rose, or cycles were skipped before it) and ``restarted`` (it began a new sequence).

``new_sequence()`` starts over on the IPOC and Delay sequence (a new RSI session after a long
silence) while the counters go on.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from fvs_rsi.protocol.errors import ProtocolError
from fvs_rsi.protocol.messages import RobotFrame

# IPOC units of slack on top of the elapsed milliseconds: reordering and receive-time jitter
# span a few cycles (16 cycles of 4 units). Farther is a jump (see above).
DEFAULT_WINDOW = 64


class CycleKind(enum.Enum):
    NEW = "new"
    DUPLICATE = "duplicate"
    STALE = "stale"
    JUMP = "jump"


@dataclass(frozen=True, slots=True)
class SessionCounters:
    """A snapshot of the session's counters, e.g. for the once-a-second summary log line.

    packets counts every datagram seen (good frames and parse errors); stale and duplicates
    count frames (and parse errors with a readable IPOC) classified so.
    """

    packets: int
    duplicates: int
    stale: int
    parse_errors: int
    restarts: int
    last_ipoc: str | None
    last_delay: int | None
    max_delay: int | None
    delay_rises: int
    missed: int = 0
    jumps: int = 0


class RsiSession:
    """The IPOC bookkeeping of one RSI connection (one robot address)."""

    def __init__(self, window: int = DEFAULT_WINDOW) -> None:
        if window < 1:
            raise ValueError("window must be at least 1 IPOC unit")
        self.window = window
        self.packets = 0
        self.duplicates = 0
        self.stale = 0
        self.parse_errors = 0
        self.restarts = 0
        self.last_ipoc: str | None = None  # the newest IPOC seen
        self.last_delay: int | None = None
        self.max_delay: int | None = None
        self.delay_rises = 0
        self.missed = 0  # cycles skipped in the IPOC sequence: packets that never arrived
        self.jumps = 0  # IPOCs outside the plausible window (see JUMP)
        self._last_number: int | None = None  # last_ipoc as a number
        self._last_s: float | None = None  # when it came (caller's clock), None if not told
        self._ipoc_step: int | None = None  # IPOC units per cycle: the smallest step forward
        self._jumped: tuple[int, float | None] | None = None  # the last JUMP, to confirm it
        self.robot_missed_answers = False  # the last frame: its Delay rose or cycles were skipped
        self.restarted = False  # the last datagram's IPOC began a new sequence

    def new_sequence(self) -> None:
        """Forget the IPOC and Delay sequence (a new RSI session); keep the counters."""
        self.last_ipoc = None
        self.last_delay = None
        self._last_number = None
        self._last_s = None
        self._ipoc_step = None
        self._jumped = None

    def on_frame(self, frame: RobotFrame, now_s: float | None = None) -> CycleKind:
        """Classify one parsed datagram and count it (``now_s``: its receive time, s)."""
        return self.on_cycle(frame.ipoc, frame.delay, now_s)

    def on_cycle(self, ipoc: str, delay: int | None, now_s: float | None = None) -> CycleKind:
        """``on_frame`` of a datagram's IPOC and Delay D alone (what the service reads)."""
        self.packets += 1
        self.robot_missed_answers = False
        if delay is not None:
            if self.last_delay is not None and delay > self.last_delay:
                self.delay_rises += 1
                self.robot_missed_answers = True
            self.last_delay = delay
            if self.max_delay is None or delay > self.max_delay:
                self.max_delay = delay
        return self._classify(ipoc, now_s)

    def on_parse_error(self, err: ProtocolError, now_s: float | None = None) -> CycleKind | None:
        """Count a refused datagram; classify its IPOC when it could be read (None otherwise).

        A NEW one is the packet to answer with a zero correction, so the robot's late counter
        does not climb while its packet is refused.
        """
        self.packets += 1
        self.parse_errors += 1
        self.robot_missed_answers = False
        return None if err.ipoc is None else self._classify(err.ipoc, now_s)

    def plausible_next(self, ipoc: str, now_s: float | None = None) -> bool:
        """Whether ``ipoc`` would be NEW in the current sequence (nothing is counted)."""
        if self._last_number is None or not (ipoc.isascii() and ipoc.isdigit()):
            return False
        return 0 < int(ipoc) - self._last_number <= self._ahead_limit(self._last_s, now_s)

    @property
    def counters(self) -> SessionCounters:
        return SessionCounters(
            packets=self.packets,
            duplicates=self.duplicates,
            stale=self.stale,
            parse_errors=self.parse_errors,
            restarts=self.restarts,
            last_ipoc=self.last_ipoc,
            last_delay=self.last_delay,
            max_delay=self.max_delay,
            delay_rises=self.delay_rises,
            missed=self.missed,
            jumps=self.jumps,
        )

    def _classify(self, ipoc: str, now_s: float | None) -> CycleKind:
        self.restarted = False
        number = int(ipoc) if ipoc.isascii() and ipoc.isdigit() else None
        last = self._last_number
        if number is None:  # the parser lets only digits through; anything else is junk
            self.jumps += 1
            return CycleKind.JUMP
        if last is None:
            return self._advance(ipoc, number, now_s)
        if number == last:  # the same value, possibly other text ("0357" after "357")
            self.duplicates += 1
            return CycleKind.DUPLICATE
        ahead = number - last
        if 0 < ahead <= self._ahead_limit(self._last_s, now_s):
            self._note_step(ahead)
            return self._advance(ipoc, number, now_s)
        if -self.window <= ahead < 0:
            self.stale += 1
            return CycleKind.STALE
        jumped = self._jumped
        if jumped is not None and 0 < number - jumped[0] <= self._ahead_limit(jumped[1], now_s):
            # Two in a row that follow each other: the robot's sequence restarted there.
            self.restarts += 1
            self.restarted = True
            self._ipoc_step = None
            return self._advance(ipoc, number, now_s)
        self.jumps += 1
        self._jumped = (number, now_s)
        return CycleKind.JUMP

    def _ahead_limit(self, then_s: float | None, now_s: float | None) -> float:
        """How far an IPOC may advance since ``then_s``: the window plus one unit a ms."""
        if then_s is None or now_s is None:
            return self.window
        return self.window + max(0.0, now_s - then_s) * 1e3

    def _note_step(self, step: int) -> None:
        if self._ipoc_step is None or step < self._ipoc_step:
            self._ipoc_step = step
        else:
            skipped = step // self._ipoc_step - 1
            self.missed += skipped
            self.robot_missed_answers = self.robot_missed_answers or skipped > 0

    def _advance(self, ipoc: str, number: int, now_s: float | None) -> CycleKind:
        self.last_ipoc = ipoc
        self._last_number = number
        self._last_s = now_s
        self._jumped = None
        return CycleKind.NEW
