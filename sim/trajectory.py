"""The --trajectory CSV: one row per closed cycle, what its packet reported.

Columns: t_s (the robot's interpolation time, cycle · cycle time), ipoc, late (1 when the
cycle got no valid answer in time), the commanded pose (RSol: x y z mm, a b c deg, in BASE),
the actual pose (RIst), the commanded axes (ASPos A1..A6 deg) and the actual axes (AIPos).
"""

from __future__ import annotations

import csv
from pathlib import Path
from types import TracebackType

from sim.rsi_robot import CycleRecord, wire_pose

_POSE = ("x_mm", "y_mm", "z_mm", "a_deg", "b_deg", "c_deg")
_AXES = tuple(f"a{i}_deg" for i in range(1, 7))
COLUMNS = (
    "t_s",
    "ipoc",
    "late",
    *(f"rsol_{name}" for name in _POSE),
    *(f"rist_{name}" for name in _POSE),
    *(f"aspos_{name}" for name in _AXES),
    *(f"aipos_{name}" for name in _AXES),
)


class TrajectoryWriter:
    """Buffered CSV rows (written after each send, in the cycle's slack)."""

    def __init__(self, path: Path) -> None:
        self._file = path.open("w", newline="", buffering=1 << 20)
        self._csv = csv.writer(self._file)
        self._csv.writerow(COLUMNS)

    def write(self, rec: CycleRecord) -> None:
        st = rec.state
        rsol = wire_pose(st.t_cmd).as_tuple()
        rist = wire_pose(st.t_act).as_tuple()
        self._csv.writerow(
            (
                f"{rec.t_s:.3f}",
                rec.ipoc,
                int(rec.late),
                *(f"{v:.4f}" for v in rsol),
                *(f"{v:.4f}" for v in rist),
                *(f"{v:.4f}" for v in st.axes_cmd_deg),
                *(f"{v:.4f}" for v in st.axes_act_deg),
            )
        )

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> TrajectoryWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
