"""Thin a stream of timestamped samples to a rate: which samples to keep (time is an argument).

Kept samples follow a fixed grid ``t0 + k / rate``: a sample is kept when it is the one nearest
the next grid time, i.e. when it reaches that time less half the last sample interval. So a
30 fps camera thinned to 10 Hz keeps every third frame even when arrival jitter puts one a
little early, and a 250 Hz cycle thinned to 50 Hz keeps every fifth. After a gap longer than a
period (the robot paused, a camera stalled) the grid restarts at the next sample instead of
emitting a burst to catch up.
"""

from __future__ import annotations

__all__ = ["Decimator"]


class Decimator:
    def __init__(self, rate_hz: float) -> None:
        if not rate_hz > 0.0:
            raise ValueError("a decimation rate must be > 0 Hz")
        self.period_s = 1.0 / rate_hz
        self._next_s: float | None = None
        self._last_s: float | None = None

    def due(self, t_s: float) -> bool:
        """Keep the sample at ``t_s`` (samples in time order)?"""
        last, self._last_s = self._last_s, t_s
        if self._next_s is None or t_s - self._next_s > self.period_s:
            self._next_s = t_s
        half_interval_s = 0.5 * (t_s - last) if last is not None else 0.0
        if t_s >= self._next_s - min(half_interval_s, 0.5 * self.period_s):
            self._next_s += self.period_s
            return True
        return False
