"""The β design of the paper's section II.A: from the Newton step to a step the robot may take.

Steps are per cycle τ (``[control] cycle_s``): translation Δt in metres, rotation Δr as a
rotation vector in radians (the servo's is (Δc, Δb, 0), so |Δr| = sqrt(Δb² + Δc²), the paper's
"total rotational increment"). Limits per cycle: v_max·τ and w_max·τ (w_max in deg/s in the
config, converted once).

``limiter = "paper"`` — exactly the paper, translation and rotation separately:

    β_p = min(β'_p·|Δt|, v_max·τ),   Δt_robot = β_p·Δt/|Δt|     (and Δt_robot = 0 if Δt = 0)
    β_r = min(β'_r·|Δr|, w_max·τ),   Δr_robot = β_r·Δr/|Δr|

so the step is β'·(Newton step) until it reaches the cap, then the cap in the Newton direction:
a linear phase at v_max, then an exponential tail with time constant τ/β' (4 s for the paper's
4 ms and 0.001). The two parts saturate independently, so while one is capped the 5-vector
leaves the Newton direction.

``limiter = "coupled"`` — one factor for the whole step (as ViSP's velocity saturation does):
u = (β'_p·Δt, β'_r·Δr), step = s·u with s = min(1, v_max·τ/|u_t|, w_max·τ/|u_r|). The direction
of u is kept (the Newton direction itself when β'_p = β'_r).

Optional acceleration limit (the paper's future work; ``a_max`` m/s², ``alpha_max`` deg/s², off
when unset): the step may change by at most a_max·τ² (alpha_max·τ²) from the previous cycle's,
i.e. the velocity by at most a_max·τ per cycle. It moves from the previous step towards the
velocity-limited one (per part in "paper" mode, by one common factor in "coupled" mode); both
ends lie inside the velocity balls, so every point between them does too and the velocity limits
still hold.

Plain floats throughout: this runs every 4 ms and numpy's per-call overhead would dominate.
"""

from __future__ import annotations

import math

from fvs_rsi.config import ControlConfig
from fvs_rsi.control.features import Vec3

_hypot = math.hypot  # |v| of a 3-vector as hypot(*v): no Python frame per norm
_ZERO: Vec3 = (0.0, 0.0, 0.0)


def _scaled(v: Vec3, k: float) -> Vec3:
    return (v[0] * k, v[1] * k, v[2] * k)


def _paper_part(v: Vec3, gain: float, cap: float) -> Vec3:
    """β = min(β'·|v|, cap); β·v/|v| (zero stays zero)."""
    n = _hypot(*v)
    if n == 0.0:
        return _ZERO
    k = min(gain * n, cap) / n
    return (v[0] * k, v[1] * k, v[2] * k)  # _scaled, written out: twice a packet


def _shrink_factor(n: float, cap: float) -> float:
    """The factor that brings a vector of norm n inside a ball of radius cap (1 if inside)."""
    return cap / n if n > cap else 1.0


def _moved_towards(prev: Vec3, wanted: Vec3, s: float) -> Vec3:
    if s >= 1.0:
        return wanted
    return (
        prev[0] + s * (wanted[0] - prev[0]),
        prev[1] + s * (wanted[1] - prev[1]),
        prev[2] + s * (wanted[2] - prev[2]),
    )


def _difference_norm(a: Vec3, b: Vec3) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2])


class StepLimiter:
    """Newton step in, robot step out, per the ``[control]`` table. Keeps the previous step
    (only the acceleration limit needs it); ``reset()`` forgets it."""

    __slots__ = (
        "_beta_p",
        "_beta_r",
        "_coupled",
        "_max_dr_change",
        "_max_dr_rad",
        "_max_dt_change",
        "_max_dt_m",
        "_prev_dr",
        "_prev_dt",
    )

    def __init__(self, control: ControlConfig) -> None:
        tau = control.cycle_s
        self._beta_p = control.beta_p
        self._beta_r = control.beta_r
        self._coupled = control.limiter == "coupled"
        self._max_dt_m = control.v_max * tau
        self._max_dr_rad = math.radians(control.w_max * tau)
        # The largest change of the step between two cycles (None: no acceleration limit).
        self._max_dt_change = None if control.a_max is None else control.a_max * tau * tau
        self._max_dr_change = (
            None if control.alpha_max is None else math.radians(control.alpha_max) * tau * tau
        )
        self._prev_dt = _ZERO
        self._prev_dr = _ZERO

    def reset(self) -> None:
        self._prev_dt = _ZERO
        self._prev_dr = _ZERO

    def limit(self, newton_dt_m: Vec3, newton_dr_rad: Vec3) -> tuple[Vec3, Vec3]:
        """The step to send: (Δt metres, Δr rotation vector radians)."""
        if self._coupled:
            dt, dr = self._coupled_velocity(newton_dt_m, newton_dr_rad)
        else:
            dt = _paper_part(newton_dt_m, self._beta_p, self._max_dt_m)
            dr = _paper_part(newton_dr_rad, self._beta_r, self._max_dr_rad)
        if self._max_dt_change is not None or self._max_dr_change is not None:
            dt, dr = self._acceleration_limited(dt, dr)
        self._prev_dt = dt
        self._prev_dr = dr
        return dt, dr

    def _coupled_velocity(self, newton_dt_m: Vec3, newton_dr_rad: Vec3) -> tuple[Vec3, Vec3]:
        u_t = _scaled(newton_dt_m, self._beta_p)
        u_r = _scaled(newton_dr_rad, self._beta_r)
        s = min(
            _shrink_factor(_hypot(*u_t), self._max_dt_m),
            _shrink_factor(_hypot(*u_r), self._max_dr_rad),
        )
        return _scaled(u_t, s), _scaled(u_r, s)

    def _acceleration_limited(self, dt: Vec3, dr: Vec3) -> tuple[Vec3, Vec3]:
        change_t = _difference_norm(dt, self._prev_dt)
        change_r = _difference_norm(dr, self._prev_dr)
        s_t = 1.0 if self._max_dt_change is None else _shrink_factor(change_t, self._max_dt_change)
        s_r = 1.0 if self._max_dr_change is None else _shrink_factor(change_r, self._max_dr_change)
        if self._coupled:
            s_t = s_r = min(s_t, s_r)
        return _moved_towards(self._prev_dt, dt, s_t), _moved_towards(self._prev_dr, dr, s_r)
