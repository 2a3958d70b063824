"""Where each answer's time went: per-packet timestamps in a preallocated ring, dumped on exit.

``serve --timing-dump FILE`` keeps, for the last ``capacity`` packets, the moments (perf_counter,
ns) the packet was taken from the socket and admitted (its source checked), the core's answer
computed, the answer sent, and the work after it (TCP pose to the camera worker, its newest
observation in, the listeners: telemetry) done; and, in a second ring, the spans of
whatever else ran on the event loop's thread that could hold a packet up: garbage collections
(gc.callbacks), the once-a-second summary, telemetry flushes, the telemetry pump (the MCAP
recording and live view: publisher.py, between packets). A packet taken late (``gap_us``,
the time since the one before, well over the 4 ms cycle) is attributed to the spans that
overlap the wait; one that is slow inside (``done_us``) to its own stages.

Recording costs five clock reads and a few array stores a packet, no allocation: the arrays
are allocated once, at start-up.
"""

from __future__ import annotations

import csv
import time
from array import array
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

_STAMPS = 5  # received, polled, computed, sent, done
_SPAN_KINDS = ("gc", "summary", "flush", "pump")


class CycleTiming:
    """The two rings: packets (5 stamps each) and spans (kind, start, end)."""

    __slots__ = ("_n", "_span_kind", "_span_n", "_spans", "_stamps", "capacity", "cycle_s")

    def __init__(self, capacity: int = 65536, cycle_s: float = 0.004) -> None:
        if capacity < 1:
            raise ValueError("the timing ring needs room for at least one packet")
        self.capacity = capacity
        self.cycle_s = cycle_s
        self._stamps = array("q", bytes(8 * _STAMPS * capacity))
        self._n = 0  # packets noted so far (the ring holds the last `capacity`)
        self._spans = array("q", bytes(8 * 2 * capacity))
        self._span_kind = array("b", bytes(capacity))
        self._span_n = 0

    def note(self, received: int, polled: int, computed: int, sent: int, done: int) -> None:
        """One answered packet's stamps (perf_counter_ns)."""
        i = (self._n % self.capacity) * _STAMPS
        s = self._stamps
        s[i] = received
        s[i + 1] = polled
        s[i + 2] = computed
        s[i + 3] = sent
        s[i + 4] = done
        self._n += 1

    def span(self, kind: str, start_ns: int, end_ns: int) -> None:
        """Something else that ran on the loop's thread from ``start_ns`` to ``end_ns``."""
        j = self._span_n % self.capacity
        self._spans[2 * j] = start_ns
        self._spans[2 * j + 1] = end_ns
        self._span_kind[j] = _SPAN_KINDS.index(kind)
        self._span_n += 1

    @contextmanager
    def timed(self, kind: str) -> Iterator[None]:
        start = time.perf_counter_ns()
        try:
            yield
        finally:
            self.span(kind, start, time.perf_counter_ns())

    @property
    def packets(self) -> int:
        return self._n

    def rows(self) -> list[tuple[int, ...]]:
        """The packets kept, oldest first: (index, received, polled, computed, sent, done)."""
        first = max(0, self._n - self.capacity)
        out = []
        for k in range(first, self._n):
            i = (k % self.capacity) * _STAMPS
            out.append((k, *self._stamps[i : i + _STAMPS]))
        return out

    def spans(self) -> list[tuple[str, int, int]]:
        first = max(0, self._span_n - self.capacity)
        out = []
        for k in range(first, self._span_n):
            j = k % self.capacity
            out.append(
                (_SPAN_KINDS[self._span_kind[j]], self._spans[2 * j], self._spans[2 * j + 1])
            )
        return out

    def late_threshold_ns(self) -> int:
        """A packet taken more than half a cycle after its due time is late for the robot."""
        return int(1.5 * self.cycle_s * 1e9)

    def dump(self, path: Path) -> dict[str, int]:
        """Write the packets as CSV (times in µs from the first packet kept; ``cause``: the
        spans overlapping a late packet's wait, "loop" when none did), the spans beside it
        (``spans_path``: kind, start on the same scale, duration), and return counts of the
        late packets by cause."""
        rows = self.rows()
        spans = self.spans()
        late_ns = self.late_threshold_ns()
        t0 = rows[0][1] if rows else 0
        causes: dict[str, int] = {}
        with path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(
                [
                    "packet",
                    "received_us",
                    "gap_us",
                    "poll_us",
                    "core_us",
                    "send_us",
                    "done_us",
                    "cause",
                ]
            )
            prev = None
            for k, rec, pol, com, sen, don in rows:
                gap = rec - prev if prev is not None else 0
                cause = ""
                if prev is not None and gap > late_ns:
                    hit = sorted({kind for kind, a, b in spans if a < rec and b > prev})
                    cause = "+".join(hit) or "loop"
                    causes[cause] = causes.get(cause, 0) + 1
                w.writerow(
                    [
                        k,
                        round((rec - t0) / 1e3, 1),
                        round(gap / 1e3, 1),
                        round((pol - rec) / 1e3, 1),
                        round((com - pol) / 1e3, 1),
                        round((sen - com) / 1e3, 1),
                        round((don - rec) / 1e3, 1),
                        cause,
                    ]
                )
                prev = rec
        with spans_path(path).open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["kind", "start_us", "duration_us"])
            for kind, a, b in spans:
                w.writerow([kind, round((a - t0) / 1e3, 1), round((b - a) / 1e3, 1)])
        return causes


def spans_path(path: Path) -> Path:
    """Where ``dump`` puts the spans: timing.csv -> timing.spans.csv."""
    return path.with_name(f"{path.stem}.spans{path.suffix or '.csv'}")
