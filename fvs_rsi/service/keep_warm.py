"""Keep the answer path warm between the robot's packets (issue 14, ``[rsi] keep_warm*``).

On this VM a packet that comes after an idle wait costs about twice one that comes back to
back (bench_core: p50 45 µs hot, ~100 µs after a 4 ms sleep): a halted vCPU loses its caches
and branch predictors, and a busy spin alone does not bring them back; running the same code
shortly before the packet and not halting after does (docs/service.md, *Keeping the answer
path warm*). The robot sends on a regular clock, so the edge knows when the next packet is due:
``lead_s`` before that it rehearses the answer path on a shadow ServiceCore and then busy-polls
the RSI socket until it is readable or ``spin_cap_s`` after the rehearsal's time has passed, and
returns, so the loop reads the packet at once (or, when none came, waits for it as usual).

The shadow is a second core built from the same settings with no record sink, fed each packet
the real core answered and each observation the real core was given, in the same order, one
cycle later (a packet in the rehearsal before the next one, the observations after it once the
next answer is out): it replays the real core's inputs (its answers are the real core's, a
cycle late, until something else is asked of the real core: a stop, a new target) and shares
no mutable object with it. Its answers are dropped: never sent, never recorded, never told
to a listener, the vision worker or the binding. An exception in the rehearsal turns keep-warm
off with one log line and leaves the real core as it was.
"""

from __future__ import annotations

import asyncio
import select
import time
from dataclasses import dataclass

import numpy as np

from fvs_rsi.config import RsiConfig, Settings
from fvs_rsi.logs import get_logger
from fvs_rsi.service.core import SESSION_GAP_S, ServiceCore
from fvs_rsi.vision.observation import HoleObservation

log = get_logger("fvs_rsi.service")

# The measured cycle follows the robot's receive intervals by this fraction of each one within
# ±5 % of the configured cycle (a robot's clock is a quartz's; a packet read late, lost or
# doubled is not a cycle).
_CYCLE_GAIN = 1.0 / 16.0
_CYCLE_TOLERANCE = 0.05
_MAX_PENDING = 4
# A packet later than its due time moves the robot's clock estimate by this fraction of it.
_PHASE_GAIN = 1.0 / 32.0
# uvloop's timers count whole milliseconds: a call_later here fired 430 µs early to 570 µs late
# (500 timers of 2.3-2.9 ms). So the timer is set this much before the rehearsal is due, and the
# callback spins (without halting) to the rehearsal's time.
_TIMER_EARLY_S = 0.0006

# An observation as ServiceCore.on_observation takes it: capture time (s), found, T_cam_hole
# (4x4, m), quality.
_Observation = tuple[float, bool, "np.ndarray | None", float]


@dataclass(slots=True)
class KeepWarmCounts:
    rehearsals: int = 0  # packets replayed on the shadow
    woke_on_packet: int = 0  # spins that ended with the socket readable
    overlapped: int = 0  # of which the packet had come during the rehearsal (it waited)
    capped: int = 0  # spins that ended at the cap (a late, lost or absent packet)
    spin_ns: int = 0  # wall time spent spinning, all spins


class Rehearsal:
    """The shadow core and the inputs it has still to replay (sans I/O: no clock, no socket)."""

    def __init__(self, shadow: ServiceCore) -> None:
        if shadow.records is not None:
            raise ValueError("the shadow core must have no record sink")
        self._shadow = shadow
        # Each packet the real core answered since the last replay, its receive time (s,
        # monotonic) and the observations given to the real core after it; at most
        # _MAX_PENDING (older ones are dropped: the shadow then sees lost packets, a worse
        # replica only).
        self._pending: list[tuple[bytes, float, list[_Observation]]] = []
        # The observations after the last packet replayed, still to be replayed (catch_up).
        self._owed: list[_Observation] = []

    def note(self, data: bytes, now_s: float) -> None:
        pending = self._pending
        if len(pending) >= _MAX_PENDING:
            del pending[0]
        pending.append((data, now_s, []))

    def note_observation(
        self, capture_time_s: float, found: bool, t_cam_hole: np.ndarray | None, quality: float
    ) -> None:
        """An observation the real core was given after the last noted packet (one before any
        packet is not replayed). The shadow gets its own copy of the pose: with camera fusion
        the real core keeps the very array it was given."""
        if self._pending:
            copy = None if t_cam_hole is None else np.array(t_cam_hole, dtype=float)
            self._pending[-1][2].append((capture_time_s, found, copy, quality))

    def run(self) -> int:
        """Replay the noted packets and observations on the shadow (its answers dropped), in
        the order the real core had them; how many packets were replayed. The observations
        after the last packet are owed, for catch_up: run in the lead before the next packet,
        taking a camera frame in (~0.2 ms, the fusion's interpolation) made that packet wait
        for the rehearsal (at 30 fps, 5 % of the packets), and it is no part of the answer's
        path to warm."""
        pending, self._pending = self._pending, []
        shadow = self._shadow
        for data, now_s, observations in pending:
            self.catch_up()
            shadow.on_datagram(data, now_s)
            self._owed = observations
        return len(pending)

    def catch_up(self) -> None:
        """Replay the observations owed since the last run (the edge calls it after the next
        answer is out, in the idle rest of the cycle)."""
        owed, self._owed = self._owed, []
        for obs in owed:
            self._shadow.on_observation(*obs)


def keep_warm_wanted(rsi: RsiConfig, sched_fifo: bool, cpus: int) -> tuple[bool, str]:
    """Whether keep-warm runs (``[rsi] keep_warm``), and why, for the serving line. ``auto``:
    only at SCHED_FIFO (``sched_fifo``: realtime_priority was granted) with ``cpus`` >= 2 the
    process may use. A spinning process at SCHED_OTHER is preempted and then misses its packet
    (its tail was worse than off, docs/service.md); on one CPU the spin's quarter of a core
    would be the camera worker's."""
    if rsi.keep_warm != "auto":
        return rsi.keep_warm == "on", f"keep_warm = {rsi.keep_warm}"
    if not sched_fifo:
        return False, "auto: off without SCHED_FIFO ([rsi] realtime_priority not in effect)"
    if cpus < 2:
        return False, "auto: off on one CPU (the spin would take the camera worker's time)"
    return True, f"auto: on (SCHED_FIFO, {cpus} CPUs)"


def keep_warm_for(settings: Settings) -> KeepWarm:
    """Keep-warm at ``[rsi] keep_warm_lead_us`` / ``keep_warm_spin_cap_us``, its shadow core
    built from the same settings, with no record sink."""
    rsi = settings.rsi
    return KeepWarm(
        Rehearsal(ServiceCore(settings)),
        rsi.keep_warm_lead_us * 1e-6,
        rsi.keep_warm_spin_cap_us * 1e-6,
        settings.control.cycle_s,
    )


class KeepWarm:
    """The asyncio side: after each answer, a timer ``lead_s`` before the next packet is due
    (the last receive time plus the measured cycle) runs the rehearsal and then spins on the
    socket's readiness until ``spin_cap_s`` after that time at most."""

    def __init__(
        self, rehearsal: Rehearsal, lead_s: float, spin_cap_s: float, cycle_s: float
    ) -> None:
        if not (0.0 < lead_s <= spin_cap_s):
            raise ValueError("keep-warm needs 0 < lead <= spin cap")
        self._rehearsal = rehearsal
        self._lead_s = lead_s
        self._cap_s = spin_cap_s
        self._cycle_s = cycle_s  # configured; the measured one starts there
        self.cycle_s = cycle_s
        self._last_s: float | None = None
        self._rehearse_at_s = 0.0  # monotonic: the next packet due, less the lead
        self._due_s: float | None = None  # monotonic: when the next packet is due
        self._poll: select.poll | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._timer: asyncio.TimerHandle | None = None
        self.enabled = True
        self.counts = KeepWarmCounts()

    def attach(self, loop: asyncio.AbstractEventLoop, fd: int) -> None:
        """The loop the timer runs on and the RSI socket's file descriptor to poll."""
        poll = select.poll()
        poll.register(fd, select.POLLIN)
        self._poll = poll
        self._loop = loop

    def after_answer(self, data: bytes, now_s: float, obs: HoleObservation | None) -> None:
        """The real core answered ``data`` received at ``now_s`` (and was then given ``obs``):
        note both for the rehearsal and set the timer for the next packet. Called on the
        answer's path, after the answer is out: whatever goes wrong here turns keep-warm off,
        never reaches the caller."""
        if not self.enabled or self._loop is None:
            return
        try:
            self._note(data, now_s, obs)
        except Exception as exc:
            self._fail(exc)

    def _note(self, data: bytes, now_s: float, obs: HoleObservation | None) -> None:
        assert self._loop is not None
        last, self._last_s = self._last_s, now_s
        if last is not None:
            dt = now_s - last
            if abs(dt - self._cycle_s) < _CYCLE_TOLERANCE * self._cycle_s:
                self.cycle_s += (dt - self.cycle_s) * _CYCLE_GAIN
            elif dt > SESSION_GAP_S:  # a new session: the robot's clock may have a new rate
                self.cycle_s = self._cycle_s
        rehearsal = self._rehearsal
        rehearsal.catch_up()  # before this packet: the shadow has them in the real core's order
        rehearsal.note(data, now_s)
        if obs is not None:
            rehearsal.note_observation(obs.capture_time_s, obs.found, obs.t_cam_hole, obs.quality)
        if self._timer is not None:
            self._timer.cancel()  # a second packet in a cycle: time from the newest
        self._rehearse_at_s = self._on_time_s(now_s) + self.cycle_s - self._lead_s
        delay_s = self._rehearse_at_s - _TIMER_EARLY_S - time.monotonic()
        self._timer = self._loop.call_later(max(delay_s, 0.0), self._warm)

    def _fail(self, exc: Exception) -> None:
        """Keep-warm only warms: on any fault it is off for good, said in one line."""
        self.enabled = False
        self.close()
        log.error("keep-warm off: its rehearsal failed", error=repr(exc)[:200])

    def _on_time_s(self, now_s: float) -> float:
        """When the packet received at ``now_s`` would have come had nothing held it up: the
        robot's clock is regular, and a packet read late (the VM descheduled, the loop busy)
        would put the next rehearsal late by as much, onto the packet. So the clock is followed
        by its earliest arrivals: an earlier packet moves it at once, a later one by
        _PHASE_GAIN of its lateness (the cycle estimate's error is then taken up), one more
        than half a cycle off (a lost packet, a new session) sets it anew."""
        due_s = self._due_s
        if due_s is None or abs(now_s - due_s) > 0.5 * self.cycle_s or now_s < due_s:
            on_time_s = now_s
        else:
            on_time_s = due_s + (now_s - due_s) * _PHASE_GAIN
        self._due_s = on_time_s + self.cycle_s
        return on_time_s

    def close(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        self._poll = None

    def _warm(self) -> None:
        self._timer = None
        poll = self._poll
        if not self.enabled or poll is None:
            return
        # Spin, never halting the vCPU (a zero-timeout poll returns at once), to the rehearsal's
        # time, rehearse, and spin on until the packet is queued or the cap has passed; then the
        # loop's own poll finds the socket readable and reads the packet at once.
        t0_ns = time.perf_counter_ns()
        readable = _spin(poll, int(self._rehearse_at_s * 1e9))
        if not readable:
            try:
                self.counts.rehearsals += self._rehearsal.run()
            except Exception as exc:
                self._fail(exc)
                return
            if poll.poll(0):  # the packet came while the rehearsal ran: it waited for it
                self.counts.overlapped += 1
                readable = True
            else:
                readable = _spin(poll, int((self._rehearse_at_s + self._cap_s) * 1e9))
        if readable:
            self.counts.woke_on_packet += 1
        else:
            self.counts.capped += 1
        self.counts.spin_ns += time.perf_counter_ns() - t0_ns

    def totals(self) -> dict[str, float | int | bool]:
        c = self.counts
        return {
            "enabled": self.enabled,
            "rehearsals": c.rehearsals,
            "woke_on_packet": c.woke_on_packet,
            "overlapped": c.overlapped,
            "capped": c.capped,
            "spin_s": round(c.spin_ns * 1e-9, 3),
            "cycle_us": round(self.cycle_s * 1e6, 1),
        }


def _spin(poll: select.poll, until_ns: int) -> bool:
    """Busy-poll the socket until time.monotonic_ns() reaches ``until_ns``; whether it became
    readable first."""
    while not poll.poll(0):
        if time.monotonic_ns() >= until_ns:
            return False
    return True
