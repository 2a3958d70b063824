"""Per-cycle recording (``fvs-rsi serve --record FILE.csv``), off the packet path.

The core appends one small immutable record per cycle to a bounded deque (an append, no
formatting, no I/O); the once-a-second supervision task formats and writes what has collected
(≈250 rows, between two packets; its cost: docs/service.md). If writing ever falls behind by
more than the buffer, the oldest rows are dropped (``rows_written`` then falls short of the
cycle count) rather than letting memory grow or the packet path wait.
"""

from __future__ import annotations

import csv
from collections import deque
from pathlib import Path

from fvs_rsi.service.core import CycleRecord

HEADER = (
    "t_s",
    "ipoc",
    "rist_x_mm",
    "rist_y_mm",
    "rist_z_mm",
    "rist_a_deg",
    "rist_b_deg",
    "rist_c_deg",
    "e1_m",
    "e2_m",
    "e3_m",
    "e4_m",
    "e5_m",
    "korr_x_mm",
    "korr_y_mm",
    "korr_z_mm",
    "korr_a_deg",
    "korr_b_deg",
    "korr_c_deg",
    "vision_age_s",
    "state",
)

BUFFER_ROWS = 10_000  # 40 s at 4 ms


class TelemetryWriter:
    def __init__(self, path: Path) -> None:
        if path.suffix.lower() != ".csv":
            raise ValueError(f"{path}: telemetry is written as CSV; name the file *.csv")
        self.path = path
        self.buffer: deque[CycleRecord] = deque(maxlen=BUFFER_ROWS)
        self.rows_written = 0
        self._file = path.open("w", newline="", encoding="ascii")
        self._csv = csv.writer(self._file)
        self._csv.writerow(HEADER)

    def flush(self) -> None:
        buf = self.buffer
        rows = []
        while buf:
            r = buf.popleft()
            error = r.error if r.error else ("",) * 5
            age = "" if r.vision_age_s is None else f"{r.vision_age_s:.4f}"
            rows.append((f"{r.t_s:.6f}", r.ipoc, *r.rist, *error, *r.korr, age, r.state))
        self._csv.writerows(rows)
        self._file.flush()
        self.rows_written += len(rows)

    def close(self) -> None:
        self.flush()
        self._file.close()
