"""Percentile summaries of timing samples (seconds in, microseconds out): the service's answer
times and the emulator's round trips are summarised alike."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

_LABELS = {50.0: "p50", 99.0: "p99", 99.9: "p999"}


def summary_us(
    samples_s: Sequence[float] | np.ndarray, percentiles: Sequence[float] = (50.0, 99.0, 99.9)
) -> dict[str, float | None]:
    """{"p50": .., "p99": .., ..., "max": ..} in microseconds (None for no samples)."""
    keys = [_LABELS.get(float(p), f"p{p:g}") for p in percentiles] + ["max"]
    values = np.asarray(samples_s, dtype=float)
    if values.size == 0:
        return dict.fromkeys(keys)
    points = np.percentile(values, list(percentiles)) * 1e6
    out: dict[str, float | None] = {
        key: round(float(v), 1) for key, v in zip(keys, points, strict=False)
    }
    out["max"] = round(float(values.max()) * 1e6, 1)
    return out
