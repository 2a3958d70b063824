"""The insertion task's phases (issue #16), as a pure state machine: measurements in, phase out.

    approach → aligned → insert → dwell → retract → done
                  ↘ (abort, any time from aligned on) → retract → done (Stop, with the reason)

- approach: the paper's visual servo brings the tool's axis onto the hole's axis at the standoff.
- aligned: within ``aligned_mm`` / ``aligned_deg``, for ``aligned_s`` in a row (leaving the band
  goes back to approach), and the hole locked in BASE from frames taken there that agree
  (control/insertion_lock.py; until then it waits in aligned). Then, once, the planned path
  (standoff → depth and back, plus braking) is checked against the POSCORR envelope: insert if
  it fits, else abort before moving in.
- insert: the tip advances along the hole axis (the caller's path, insertion_path.py) to the
  depth; dwell: holds there ``dwell_s``; retract: back to the standoff; done: Stop = 1.
- abort (lateral or axis error over its threshold, a hole estimate that jumped, blind travel
  past ``blind_max_m``, a path that would leave the envelope, a wait run out): always through
  retract, since the tool may be in the hole; the first reason is kept. Only a hard fault (the
  service stopping for its own reasons: a veto, the envelope, shutdown) ends the task at once,
  without retracting — the robot is being stopped anyway.

Every wait is bounded, so that a cell never stands at the standoff or in the hole for ever
with no word to the operator:
- approach: aligned within ``approach_timeout_s`` of its start (a camera that never sees the
  hole, a servo that never gets into the band);
- aligned: the hole locked within ``lock_timeout_s`` of first reaching the band (estimates that
  never agree: a vibrating wall, a flickering detector, two holes in view; or a tool that keeps
  leaving the band). Both end the task before it moved in: nothing to retract, done at once;
- insert, dwell, retract: the path brakes to rest on every doubtful cycle (a doubtful RIst, a
  servo problem); ``stall_timeout_s`` of them in a row abort into the retract, and in the
  retract end the task as a fault (the tool may still be in the hole: Stop, take it out by hand).
  A time-bound phase (dwell) or the path's own progress ends the other waits.

No clock: the time is an argument of every update. Phases only move forward in the order above.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from fvs_rsi.config import InsertionConfig


class Phase(enum.Enum):
    APPROACH = "approach"
    ALIGNED = "aligned"
    INSERT = "insert"
    DWELL = "dwell"
    RETRACT = "retract"
    DONE = "done"


# The order phases are entered in; an abort skips forward to RETRACT, a hard fault to DONE.
ORDER = (Phase.APPROACH, Phase.ALIGNED, Phase.INSERT, Phase.DWELL, Phase.RETRACT, Phase.DONE)
_MOVING = (Phase.INSERT, Phase.DWELL, Phase.RETRACT)


@dataclass(frozen=True, slots=True)
class Measure:
    """One cycle's view of the task. ``trusted``: the pose is fresh (or blind within the
    allowance, in the moving phases); lateral/axis are the tip's distance from the hole axis
    (mm) and the angle between tool and hole axes (deg); ``at_goal``: the path reached the
    phase's end and is at rest there."""

    trusted: bool
    lateral_mm: float
    axis_deg: float
    at_goal: bool = False
    hole_jumped: bool = False
    blind_m: float = 0.0
    path_fits: bool = True  # the planned path stays inside the POSCORR envelope
    hole_locked: bool = True  # the hole to steer in on is locked (control/insertion_lock.py)


@dataclass(slots=True)
class InsertionMachine:
    cfg: InsertionConfig
    phase: Phase = Phase.APPROACH
    reason: str | None = None  # why it aborted (None: not aborted)
    hard_fault: str | None = None  # why it ended without retracting
    entered_s: dict[Phase, float] = field(default_factory=dict)
    _since_s: float | None = None  # start of the current stretch within the aligned band
    _retracted: bool = False  # the retract reached the standoff: the tool is out
    # The bounded waits (module docstring): when this session's approach began, when the tool
    # first reached the aligned band since then, when the current run of doubtful cycles began
    # in a moving phase.
    _approach_s: float | None = None
    _band_s: float | None = None
    _stalled_s: float | None = None

    @property
    def aborted(self) -> bool:
        return self.reason is not None or self.hard_fault is not None

    @property
    def started(self) -> bool:
        """Whether the tool has begun to move in (insert entered)."""
        return Phase.INSERT in self.entered_s

    def time_s(self, now_s: float) -> dict[str, float]:
        """Seconds spent in each phase entered so far (the current one up to ``now_s``)."""
        entered = sorted(self.entered_s.items(), key=lambda kv: kv[1])
        out = {}
        for i, (phase, t0) in enumerate(entered):
            t1 = entered[i + 1][1] if i + 1 < len(entered) else now_s
            out[phase.value] = round(t1 - t0, 3)
        return out

    def insert_due(self, now_s: float) -> bool:
        """Aligned for aligned_s: the next trusted cycle in the band starts the insertion (if the
        path fits: ask then, not every cycle)."""
        since = self._since_s
        return (
            self.phase is Phase.ALIGNED
            and since is not None
            and now_s - since >= self.cfg.aligned_s
        )

    def fault(self, now_s: float, why: str) -> None:
        """The service stops for its own reason (hard fault, envelope, shutdown): done now."""
        if self.phase is not Phase.DONE:
            self.hard_fault = why
            self._enter(Phase.DONE, now_s)

    def session_restarted(self, now_s: float) -> bool:
        """A new RSI session began (the robot program ran RSI again, or came back after an
        outage past its Timeout). The tool may be in the hole, so nothing starts over from
        where the tool might be: mid-way in (insert, dwell) the task aborts and retracts;
        retracting goes on; approaching re-checks the alignment from the start. True: the task
        ended with the tool back out (done, retracted or never in), so the new session may
        begin a new task; a task a hard fault ended inside the hole stays done (Stop again)."""
        p = self.phase
        if p in (Phase.INSERT, Phase.DWELL):
            self._abort(now_s, "RSI session restarted mid-insertion")
        elif p is Phase.ALIGNED:
            self.phase = Phase.APPROACH
        self._since_s = None
        self._approach_s = self._band_s = None  # a new session's approach: the waits start again
        if p is not Phase.DONE:
            return False
        stuck = self.hard_fault is not None and self.started and not self._retracted
        return not stuck

    def expire(self, now_s: float) -> None:
        """End a wait before moving in that ran out (module docstring). Called every cycle,
        also those without a hole pose to update on (a camera that never saw the hole)."""
        if not self.entered_s:
            self.entered_s[Phase.APPROACH] = now_s
        if self.phase is not Phase.APPROACH and self.phase is not Phase.ALIGNED:
            return
        c = self.cfg
        if self._approach_s is None:
            self._approach_s = now_s
        if self._band_s is None:
            if now_s - self._approach_s > c.approach_timeout_s:
                self._give_up(
                    now_s, f"not aligned within approach_timeout_s {c.approach_timeout_s:g} s"
                )
        elif now_s - self._band_s > c.lock_timeout_s:
            why = (
                "its estimates there did not agree"
                if self.phase is Phase.ALIGNED
                else "the tool kept leaving the aligned band"
            )
            limit = f"lock_timeout_s {c.lock_timeout_s:g} s"
            self._give_up(now_s, f"hole not locked within {limit} at the standoff ({why})")

    def update(self, now_s: float, m: Measure) -> Phase:
        """One cycle; returns the phase to act in this cycle."""
        self.expire(now_s)
        p = self.phase
        if p is Phase.APPROACH or p is Phase.ALIGNED:
            self._align(now_s, m)
        elif p is not Phase.DONE and self._stalled(now_s, m):
            stall = f"held by doubtful cycles for stall_timeout_s {self.cfg.stall_timeout_s:g} s"
            if p is Phase.RETRACT:
                self.fault(now_s, f"retract {stall}")
            else:
                self._abort(now_s, f"{p.value} {stall}")
        elif p in (Phase.INSERT, Phase.DWELL):
            why = self._abort_reason(m)
            if why is not None:
                self._abort(now_s, why)
            elif p is Phase.INSERT and m.at_goal:
                self._enter(Phase.DWELL, now_s)
            elif p is Phase.DWELL and now_s - self.entered_s[Phase.DWELL] >= self.cfg.dwell_s:
                self._enter(Phase.RETRACT, now_s)
        elif p is Phase.RETRACT:
            why = self._abort_reason(m)
            if why is not None and self.reason is None:
                self.reason = why  # already on the way out: keep going, remember why
            if m.at_goal:
                self._retracted = True
                self._enter(Phase.DONE, now_s)
        return self.phase

    def _align(self, now_s: float, m: Measure) -> None:
        c = self.cfg
        inside = m.trusted and m.lateral_mm <= c.aligned_mm and m.axis_deg <= c.aligned_deg
        if not inside:
            self._since_s = None
            if self.phase is Phase.ALIGNED:
                self.phase = Phase.APPROACH  # back into the servo (entered_s keeps the first)
            return
        if self._since_s is None:
            self._since_s = now_s
            if Phase.ALIGNED not in self.entered_s:
                self.entered_s[Phase.ALIGNED] = now_s
            if self._band_s is None:
                self._band_s = now_s
            self.phase = Phase.ALIGNED
        if now_s - self._since_s >= c.aligned_s and m.hole_locked:
            if m.path_fits:
                self._enter(Phase.INSERT, now_s)
            else:
                self._abort(now_s, "planned insertion path leaves the POSCORR envelope")

    def _abort_reason(self, m: Measure) -> str | None:
        c = self.cfg
        if m.hole_jumped:
            return "hole estimate jumped"
        if m.blind_m > c.blind_limit_m:
            return f"vision lost for {m.blind_m:.3f} m of travel (blind_max_m {c.blind_limit_m:g})"
        if not m.trusted:
            return None  # a doubtful cycle says nothing about the errors; the ramps hold
        if not math.isfinite(m.lateral_mm) or m.lateral_mm > c.max_lateral_mm:
            return f"lateral error {m.lateral_mm:.2f} mm over max_lateral_mm {c.max_lateral_mm:g}"
        if not math.isfinite(m.axis_deg) or m.axis_deg > c.max_axis_deg:
            return f"axis error {m.axis_deg:.2f} deg over max_axis_deg {c.max_axis_deg:g}"
        return None

    def _stalled(self, now_s: float, m: Measure) -> bool:
        """A moving phase held by doubtful cycles (the path brakes on each) for stall_timeout_s;
        the retract's arrival at the standoff wins over it."""
        if m.trusted or (self.phase is Phase.RETRACT and m.at_goal):
            self._stalled_s = None
            return False
        if self._stalled_s is None:
            self._stalled_s = now_s
        return now_s - self._stalled_s > self.cfg.stall_timeout_s

    def _give_up(self, now_s: float, why: str) -> None:
        """A wait before moving in ran out: abort, and since the tool never moved in there is
        nothing to retract (the retract is entered and left at once, as the envelope's abort
        leaves it on its next cycle)."""
        self._abort(now_s, why)
        self._retracted = True
        self._enter(Phase.DONE, now_s)

    def _abort(self, now_s: float, why: str) -> None:
        self.reason = why
        self._enter(Phase.RETRACT, now_s)

    def _enter(self, phase: Phase, now_s: float) -> None:
        self.phase = phase
        self._stalled_s = None  # each phase gets its own stall_timeout_s
        self.entered_s.setdefault(phase, now_s)


def is_moving(phase: Phase) -> bool:
    """Phases in which the tool travels along the hole axis (blind travel allowed)."""
    return phase in _MOVING
