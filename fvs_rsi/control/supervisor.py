"""The safety supervisor: what step actually goes to the robot, given what the servo wants.

The servo proposes a camera-frame step every cycle; the supervisor decides how much of it is
sent. Its one rule for smoothness: the *magnitude* of the sent step (translation and rotation
separately) changes by at most ``decel·τ²`` (``alpha_decel·τ²``) per cycle whenever it ramps —
a velocity change of at most ``decel·τ`` per cycle, i.e. an acceleration bounded by ``decel``.

- TRACKING: the pose is trusted; the servo's step is sent, its magnitude ramped up from the
  previous one at ``decel`` (so a start or a resume never jumps from 0 to v_max in one cycle).
- RAMPING: the pose is missing, stale, doubtful, or the vision worker is gone. The last sent step
  keeps its direction and loses ``decel·τ²`` of magnitude a cycle; at 50 mm/s and 0.5 m/s² that
  is 0.1 s and 2.5 mm of blind travel. Then HOLDING (zero) until trust returns.
- The robot missed answers (its Delay D rose, or its IPOCs skipped cycles: lost packets or
  answers, an outage, a late service) or got a zero answer for a cycle: with HOLDON = 0 it
  applied no correction then and stands still, so the ramp starts again from zero
  (``robot_stood_still``, told by the core) — resuming at the last step sent would be a jump
  from rest to up to v_max in one cycle.
- STOPPING: the robot-side POSCORR envelope is near (the core reserves the braking distance),
  or the service is shutting down: the step first ramps down at ``decel`` from the last one sent
  (no jerk), and only at rest does the answer carry Stop = 1 with a zero correction, for
  ``stop_cycles`` cycles, then STOPPED. A *hard* stop (a non-finite output, an internal error)
  skips the ramp: Stop = 1 at once.
- The core tells what was actually sent (``sent``: after the smoothing stage, the velocity fit
  and the last check), so every ramp starts from the robot's real step.

Time is an argument (the cycle period); no clock is read here.
"""

from __future__ import annotations

import enum
import math
from typing import NamedTuple

import numpy as np

from fvs_rsi.control.features import Vec3


class State(enum.Enum):
    WAITING = "waiting"  # no hole pose seen yet
    TRACKING = "tracking"
    RAMPING = "ramping"
    HOLDING = "holding"
    STOPPING = "stopping"
    STOPPED = "stopped"


# A NamedTuple, not a frozen dataclass: as immutable, and built in a quarter of the time (one
# or more a packet, issue 14).
class Decision(NamedTuple):
    dp: Vec3  # camera-frame translation step, metres
    drot: Vec3  # camera-frame rotation step (rotation vector), radians
    stop: bool
    message: str | None

    @property
    def dp_m(self) -> np.ndarray:
        return np.array(self.dp)

    @property
    def drot_rad(self) -> np.ndarray:
        return np.array(self.drot)


_hypot = math.hypot  # |v| of a 3-vector as hypot(*v): no Python frame per norm
_ZERO3: Vec3 = (0.0, 0.0, 0.0)


class Supervisor:
    def __init__(
        self, cycle_s: float, decel: float, alpha_decel_deg: float, stop_cycles: int
    ) -> None:
        self._dv_m = decel * cycle_s * cycle_s
        self._dw_rad = math.radians(alpha_decel_deg) * cycle_s * cycle_s
        self._stop_cycles = stop_cycles
        self.state = State.WAITING
        self.reason: str | None = None
        self._last_dp = _ZERO3
        self._last_drot = _ZERO3
        self._stop_left = 0
        self._stop_message: str | None = None

    def reset(self) -> None:
        """A new RSI session: forget the previous motion and any stop."""
        self.state = State.WAITING
        self.reason = None
        self._last_dp = _ZERO3
        self._last_drot = _ZERO3
        self._stop_left = 0
        self._stop_message = None

    def request_stop(self, message: str, hard: bool = False) -> None:
        """Stop: ramp down first, then Stop = 1; ``hard``: Stop = 1 from the next answer."""
        if hard:
            self._last_dp = _ZERO3
            self._last_drot = _ZERO3
        if self.state not in (State.STOPPING, State.STOPPED):
            self.state = State.STOPPING
            self._stop_left = self._stop_cycles
            self._stop_message = message
            self.reason = message

    def sent(self, dp_m: Vec3 | np.ndarray, drot_rad: Vec3 | np.ndarray) -> None:
        """The step that actually went out this cycle (what the next ramp continues from)."""
        # (the core passes tuples: the conversion only for a numpy vector)
        self._last_dp = dp_m if dp_m.__class__ is tuple else _vec3(dp_m)
        self._last_drot = drot_rad if drot_rad.__class__ is tuple else _vec3(drot_rad)

    @property
    def sending_stop(self) -> bool:
        """Whether answers now carry Stop = 1 (a stop that has finished braking)."""
        if self.state is State.STOPPED:
            return True
        braking = any(self._last_dp) or any(self._last_drot)
        return self.state is State.STOPPING and not braking

    def robot_stood_still(self) -> None:
        """The robot applied zero in the cycles before this one (late answers, HOLDON = 0):
        ramps continue from rest, not from the last step sent."""
        self._last_dp = _ZERO3
        self._last_drot = _ZERO3

    def decide(
        self,
        dp_m: Vec3 | np.ndarray | None,
        drot_rad: Vec3 | np.ndarray | None,
        doubt: str | None,
    ) -> Decision:
        """One cycle. ``dp_m``/``drot_rad``: the servo's step (None when there is no pose at
        all); ``doubt``: why the pose is not trusted this cycle (None = trusted)."""
        if self.state in (State.STOPPING, State.STOPPED):
            return self._stopping()
        if dp_m is None or drot_rad is None or doubt is not None:
            return self._ramp_down(doubt or "no hole pose")
        self.state = State.TRACKING
        self.reason = None
        if dp_m.__class__ is not tuple or drot_rad.__class__ is not tuple:
            dp_m, drot_rad = _vec3(dp_m), _vec3(drot_rad)
        dp = self._last_dp = _ramped_towards(self._last_dp, dp_m, self._dv_m)
        drot = self._last_drot = _ramped_towards(self._last_drot, drot_rad, self._dw_rad)
        return Decision(dp, drot, False, None)

    def _ramp_down(self, why: str) -> Decision:
        if self.state is not State.WAITING:
            self.reason = why
        dp = _shrunk(self._last_dp, self._dv_m)
        drot = _shrunk(self._last_drot, self._dw_rad)
        # _shrunk gives _ZERO3 itself or a step longer than the decrement: identity is enough.
        moving = dp is not _ZERO3 or drot is not _ZERO3
        if self.state is not State.WAITING:
            self.state = State.RAMPING if moving else State.HOLDING
        return self._send(dp, drot)

    def _stopping(self) -> Decision:
        if any(self._last_dp) or any(self._last_drot):  # still moving: brake first
            dp = _shrunk(self._last_dp, self._dv_m)
            drot = _shrunk(self._last_drot, self._dw_rad)
            self._last_dp, self._last_drot = dp, drot
            return Decision(dp, drot, False, self._stop_message)
        if self._stop_left > 0:
            self._stop_left -= 1
            if self._stop_left == 0:
                self.state = State.STOPPED
        return Decision(_ZERO3, _ZERO3, True, self._stop_message)

    def _send(self, dp: Vec3, drot: Vec3) -> Decision:
        self._last_dp = dp
        self._last_drot = drot
        return Decision(dp, drot, False, None)


def _vec3(v: Vec3 | np.ndarray) -> Vec3:
    """A step as three floats (the core passes them so; a numpy 3-vector is converted)."""
    if isinstance(v, tuple):
        return v
    x, y, z = v.tolist()
    return (x, y, z)


def _scaled(v: Vec3, k: float) -> Vec3:
    return (v[0] * k, v[1] * k, v[2] * k)


def _ramped_towards(last: Vec3, wanted: Vec3, max_growth: float) -> Vec3:
    """``wanted``, its magnitude capped at |last| + max_growth (it may shrink freely: the servo
    itself only shrinks smoothly, on the exponential tail)."""
    wanted_norm = _hypot(*wanted)
    cap = _hypot(*last) + max_growth
    if wanted_norm <= cap:
        return wanted
    return _scaled(wanted, cap / wanted_norm)


def _shrunk(last: Vec3, decrement: float) -> Vec3:
    if last is _ZERO3:  # at rest, as most cycles without a pose are: nothing to compute
        return last
    n = _hypot(*last)
    if n <= decrement:
        return _ZERO3
    return _scaled(last, (n - decrement) / n)
