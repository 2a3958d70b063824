"""Thin a stream of timestamped samples to a rate: which samples to keep (time is an argument).

Kept samples follow a fixed grid ``t0 + k / rate``: a sample is kept when it reaches the next
grid time less a quarter period of slack, so a 30 fps camera thinned to 10 Hz keeps every third
frame even when arrival jitter puts one a little early, and a 250 Hz cycle thinned to 50 Hz
keeps every fifth. After a gap longer than a period (the robot paused, a camera stalled) the
grid restarts at the next sample instead of emitting a burst to catch up.
"""

from __future__ import annotations

__all__ = ["Decimator"]


class Decimator:
    def __init__(self, rate_hz: float) -> None:
        if not rate_hz > 0.0:
            raise ValueError("a decimation rate must be > 0 Hz")
        self.period_s = 1.0 / rate_hz
        self._slack_s = 0.25 * self.period_s
        self._next_s: float | None = None

    def due(self, t_s: float) -> bool:
        """Keep the sample at ``t_s`` (samples in time order)?"""
        if self._next_s is None or t_s - self._next_s > self.period_s:
            self._next_s = t_s
        if t_s >= self._next_s - self._slack_s:
            self._next_s += self.period_s
            return True
        return False
