"""Following the robot's IPOC sequence: pure counters, no clock, no sockets.

The robot sends one <Rob> per interpolation cycle (4 ms with #IPO_FAST) whatever the sensor
does, each with a new IPOC. The IPOC is opaque (+1 per packet on some controllers and
simulators, +4 per cycle on others), so the only facts used are order and equality:

- NEW: an IPOC after the newest one seen (numerically, when both are digits; any different
  text otherwise). It is the packet to answer.
- DUPLICATE: the same IPOC again (a repeated datagram).
- STALE: an IPOC older than the newest one seen: a reordered datagram whose cycle is over;
  the robot no longer matches an answer to it.

A robot that restarts RSI (RSI_OFF / RSI_ON, a controller reboot) may start its IPOC again from
a small number. A step back by more than ``restart_window`` IPOC units is therefore read as a new
sequence (NEW, counted in ``restarts``) rather than as one stale packet after another, which
would leave the robot unanswered until its RSI timeout.

The robot's Delay D (its count of late answers) is tracked: ``last_delay``, ``max_delay`` and
``delay_rises`` (how many packets showed a higher D than the one before).

Packets that never arrived are counted too: the IPOC's step per cycle is learnt as the smallest
forward step seen, and a NEW IPOC further ahead than that (but within ``restart_window``)
skipped ``missed`` cycles (lost, or reordered and still to come). Each such cycle went
unanswered on the robot's side.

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

# IPOC units; reordering spans a few cycles at most (a cycle is 1 or 4 units), so a step back
# larger than a second's worth of either is a restart.
DEFAULT_RESTART_WINDOW = 1000


class CycleKind(enum.Enum):
    NEW = "new"
    DUPLICATE = "duplicate"
    STALE = "stale"


@dataclass(frozen=True, slots=True)
class SessionCounters:
    """A snapshot of the session's counters, e.g. for the once-a-second summary log line.

    packets counts every datagram seen (good frames and parse errors); stale and duplicates
    count frames (and parse errors with a readable IPOC) classified so.
    """

    packets: int
    answers: int
    duplicates: int
    stale: int
    parse_errors: int
    restarts: int
    last_ipoc: str | None
    last_delay: int | None
    max_delay: int | None
    delay_rises: int
    missed: int = 0


class RsiSession:
    """The IPOC bookkeeping of one RSI connection (one robot address)."""

    def __init__(self, restart_window: int = DEFAULT_RESTART_WINDOW) -> None:
        if restart_window < 1:
            raise ValueError("restart_window must be at least 1 IPOC unit")
        self.restart_window = restart_window
        self.packets = 0
        self.answers = 0
        self.duplicates = 0
        self.stale = 0
        self.parse_errors = 0
        self.restarts = 0
        self.last_ipoc: str | None = None  # the newest IPOC seen
        self.last_delay: int | None = None
        self.max_delay: int | None = None
        self.delay_rises = 0
        self.missed = 0  # cycles skipped in the IPOC sequence: packets that never arrived
        self._last_number: int | None = None  # last_ipoc as a number, None if not digits
        self._ipoc_step: int | None = None  # IPOC units per cycle: the smallest step forward
        self.robot_missed_answers = False  # the last frame: its Delay rose or cycles were skipped
        self.restarted = False  # the last datagram's IPOC began a new sequence

    def new_sequence(self) -> None:
        """Forget the IPOC and Delay sequence (a new RSI session); keep the counters."""
        self.last_ipoc = None
        self.last_delay = None
        self._last_number = None
        self._ipoc_step = None

    def on_frame(self, frame: RobotFrame) -> CycleKind:
        """Classify one parsed datagram and count it."""
        self.packets += 1
        self.robot_missed_answers = False
        delay = frame.delay
        if delay is not None:
            if self.last_delay is not None and delay > self.last_delay:
                self.delay_rises += 1
                self.robot_missed_answers = True
            self.last_delay = delay
            if self.max_delay is None or delay > self.max_delay:
                self.max_delay = delay
        return self._classify(frame.ipoc)

    def on_parse_error(self, err: ProtocolError) -> CycleKind | None:
        """Count a refused datagram; classify its IPOC when it could be read (None otherwise).

        A NEW one is the packet to answer with a zero correction, so the robot's late counter
        does not climb while its packet is refused.
        """
        self.packets += 1
        self.parse_errors += 1
        self.robot_missed_answers = False
        return None if err.ipoc is None else self._classify(err.ipoc)

    def on_answer(self) -> None:
        self.answers += 1

    @property
    def counters(self) -> SessionCounters:
        return SessionCounters(
            packets=self.packets,
            answers=self.answers,
            duplicates=self.duplicates,
            stale=self.stale,
            parse_errors=self.parse_errors,
            restarts=self.restarts,
            last_ipoc=self.last_ipoc,
            last_delay=self.last_delay,
            max_delay=self.max_delay,
            delay_rises=self.delay_rises,
            missed=self.missed,
        )

    def _classify(self, ipoc: str) -> CycleKind:
        self.restarted = False
        last = self.last_ipoc
        if last is None:
            return self._advance(ipoc)
        if ipoc == last:
            self.duplicates += 1
            return CycleKind.DUPLICATE
        number = int(ipoc) if ipoc.isascii() and ipoc.isdigit() else None
        last_number = self._last_number
        if number is None or last_number is None:
            return self._advance(ipoc, number)
        if number > last_number:
            self._note_step(number - last_number)
            return self._advance(ipoc, number)
        if number == last_number:  # same value, other text ("0357" after "357")
            self.duplicates += 1
            return CycleKind.DUPLICATE
        if last_number - number > self.restart_window:
            self.restarts += 1
            self.restarted = True
            return self._advance(ipoc, number)
        self.stale += 1
        return CycleKind.STALE

    def _note_step(self, step: int) -> None:
        if step > self.restart_window:  # not lost packets: another sequence (cf. restarts)
            return
        if self._ipoc_step is None or step < self._ipoc_step:
            self._ipoc_step = step
        else:
            skipped = step // self._ipoc_step - 1
            self.missed += skipped
            self.robot_missed_answers = self.robot_missed_answers or skipped > 0

    def _advance(self, ipoc: str, number: int | None = None) -> CycleKind:
        if number is None and ipoc.isascii() and ipoc.isdigit():
            number = int(ipoc)
        self.last_ipoc = ipoc
        self._last_number = number
        return CycleKind.NEW
