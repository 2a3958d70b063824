"""A bounded, preallocated buffer between the 4 ms packet path and whoever reads it later.

The packet path only stores a reference into a slot of a list allocated once (no growth, no
formatting, no I/O: ~0.1 µs); the reader (the telemetry pump on the event loop, between packets)
takes what collected since it last looked. If the reader falls behind by more than the capacity,
the oldest items are overwritten and counted in ``dropped`` rather than letting memory grow or
the packet path wait. One thread only (the event loop's): no locks.
"""

from __future__ import annotations

from typing import Generic, TypeVar

T = TypeVar("T")

__all__ = ["RecordRing"]


class RecordRing(Generic[T]):
    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError("a record ring needs at least one slot")
        self._slots: list[T | None] = [None] * capacity
        self._capacity = capacity
        self._written = 0  # items ever appended
        self._read = 0  # items ever taken (or dropped)
        self.dropped = 0

    def append(self, item: T, /) -> None:
        self._slots[self._written % self._capacity] = item
        self._written += 1

    def take(self) -> list[T]:
        """Everything appended since the last take, oldest first."""
        start = max(self._read, self._written - self._capacity)
        self.dropped += start - self._read
        cap, slots = self._capacity, self._slots
        items = [slots[k % cap] for k in range(start, self._written)]
        self._read = self._written
        return items  # type: ignore[return-value]  # every slot in range was written

    def __len__(self) -> int:
        return min(self._written - self._read, self._capacity)
