"""Network and timing faults on demand, for the reliability work (seeded, so a run repeats).

Every decision is a draw from one random.Random(seed), taken only for the faults that are
switched on, so a fault-free run consumes nothing and a given seed and fault set always hurt
the same cycles. The emulator's UDP edge asks before each send and on each arriving answer.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Literal

Outbound = Literal["send", "drop", "duplicate", "reorder"]


@dataclass(frozen=True, slots=True)
class FaultConfig:
    drop_answers: float = 0.0  # fraction of answers lost before they reach RSI
    drop_packets: float = 0.0  # fraction of <Rob> packets never sent
    duplicate_packets: float = 0.0  # fraction of packets sent twice
    reorder_packets: float = 0.0  # fraction of packets held back and sent after the next one
    delay_answers_s: float = 0.0  # extra time before an answer reaches RSI ...
    delay_fraction: float = 1.0  # ... for this fraction of the answers
    outage_start_cycle: int | None = None  # nothing goes out or comes in for outage_cycles
    outage_cycles: int = 0
    send_jitter_s: float = 0.0  # each send moved later by a uniform draw in [0, this]
    seed: int = 0

    def __post_init__(self) -> None:
        fractions = (
            self.drop_answers,
            self.drop_packets,
            self.duplicate_packets,
            self.reorder_packets,
            self.delay_fraction,
        )
        if not all(0.0 <= f <= 1.0 for f in fractions):
            raise ValueError("fault fractions must lie in [0, 1]")
        if self.delay_answers_s < 0.0 or self.send_jitter_s < 0.0 or self.outage_cycles < 0:
            raise ValueError("fault delays, jitter and outage length must be >= 0")

    def describe(self) -> str:
        parts = []
        for name, value in (
            ("drop answers", self.drop_answers),
            ("drop packets", self.drop_packets),
            ("duplicate packets", self.duplicate_packets),
            ("reorder packets", self.reorder_packets),
        ):
            if value:
                parts.append(f"{name} {value:.1%}")
        if self.delay_answers_s:
            ms = self.delay_answers_s * 1e3
            parts.append(f"delay {self.delay_fraction:.0%} of answers by {ms:g} ms")
        if self.outage_start_cycle is not None and self.outage_cycles:
            start = self.outage_start_cycle
            parts.append(f"outage of {self.outage_cycles} cycles at cycle {start}")
        if self.send_jitter_s:
            parts.append(f"send jitter up to {self.send_jitter_s * 1e6:g} us")
        return "faults: " + (", ".join(parts) + f" (seed {self.seed})" if parts else "none")


class FaultPlan:
    """The seeded decisions, with counts of what was done."""

    def __init__(self, cfg: FaultConfig) -> None:
        self.cfg = cfg
        self._rng = random.Random(cfg.seed)
        self.counts: dict[str, int] = {
            "dropped_packets": 0,
            "dropped_answers": 0,
            "duplicated_packets": 0,
            "reordered_packets": 0,
            "delayed_answers": 0,
            "outage_packets": 0,
            "outage_answers": 0,
        }

    def in_outage(self, cycle: int) -> bool:
        start = self.cfg.outage_start_cycle
        return start is not None and start <= cycle < start + self.cfg.outage_cycles

    def send_offset_s(self) -> float:
        jitter = self.cfg.send_jitter_s
        return self._rng.uniform(0.0, jitter) if jitter else 0.0

    def outbound(self, cycle: int) -> Outbound:
        """What happens to this cycle's packet."""
        cfg = self.cfg
        if self.in_outage(cycle):
            self.counts["outage_packets"] += 1
            return "drop"
        if cfg.drop_packets and self._rng.random() < cfg.drop_packets:
            self.counts["dropped_packets"] += 1
            return "drop"
        if cfg.reorder_packets and self._rng.random() < cfg.reorder_packets:
            self.counts["reordered_packets"] += 1
            return "reorder"
        if cfg.duplicate_packets and self._rng.random() < cfg.duplicate_packets:
            self.counts["duplicated_packets"] += 1
            return "duplicate"
        return "send"

    def inbound(self, cycle: int) -> float | None:
        """None: the answer is lost; else the delay (s) before it reaches RSI."""
        cfg = self.cfg
        if self.in_outage(cycle):
            self.counts["outage_answers"] += 1
            return None
        if cfg.drop_answers and self._rng.random() < cfg.drop_answers:
            self.counts["dropped_answers"] += 1
            return None
        if cfg.delay_answers_s and self._rng.random() < cfg.delay_fraction:
            self.counts["delayed_answers"] += 1
            return cfg.delay_answers_s
        return 0.0
