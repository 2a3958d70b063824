"""How the actual axes (AIPos, hence RIst) follow the commanded ones (ASPos): a dead time of a
few interpolation cycles, then a first-order lag per axis (pure).

actual(k+1) = actual(k) + α·(commanded(k - delay) - actual(k)),  α = 1 - exp(-dt/τ)

so a constant command is reached exponentially with time constant τ after `delay_cycles`; τ = 0
is a pure delay. The lag acts on the axes (each axis has its own servo); RIst is the forward
kinematics of the lagged axes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

Axes = tuple[float, ...]


@dataclass(frozen=True, slots=True)
class LagState:
    pending: tuple[Axes, ...]  # commanded axes not yet seen by the servos, oldest first
    actual: Axes  # the servos' position, degrees


@dataclass(frozen=True, slots=True)
class ServoLag:
    delay_cycles: int = 2
    time_constant_s: float = 0.012

    def __post_init__(self) -> None:
        if self.delay_cycles < 0 or not (self.time_constant_s >= 0.0):
            raise ValueError("servo lag needs delay_cycles >= 0 and time_constant_s >= 0")

    def initial(self, axes_deg: Sequence[float]) -> LagState:
        """At rest: the servos are where the command is and have been for a while."""
        axes = tuple(float(v) for v in axes_deg)
        return LagState(pending=(axes,) * self.delay_cycles, actual=axes)

    def step(self, state: LagState, commanded_deg: Sequence[float], dt_s: float) -> LagState:
        """One interpolation cycle of dt_s with the new command."""
        queue = (*state.pending, tuple(float(v) for v in commanded_deg))
        target, pending = queue[0], queue[1:]
        if self.time_constant_s == 0.0:
            return LagState(pending=pending, actual=target)
        alpha = 1.0 - math.exp(-dt_s / self.time_constant_s)
        actual = tuple(a + alpha * (t - a) for a, t in zip(state.actual, target, strict=True))
        return LagState(pending=pending, actual=actual)

    def describe(self) -> str:
        return (
            f"servo lag: {self.delay_cycles} cycles dead time, then a first-order lag of "
            f"tau = {self.time_constant_s * 1e3:g} ms"
        )
