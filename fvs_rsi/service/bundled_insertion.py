"""``fvs-rsi demo --insert`` (issue #16): the insertion task on the bundled emulator, judged on
the scene's ground truth.

- ``insert_settings``: the demo's settings with ``[insertion]`` enabled (validated again, so the
  target is the one the tool and standoff imply and every cross-check runs) and, unless the
  config sets ``[rsi.poscorr]``, an envelope the scenario's whole path fits in: the approach
  moves the flange about 0.35 m, the insertion 0.65 m more along the hole axis (base +X), and the
  default ±0.5 m would make the service refuse to start it (as it should).
- ``emulator_args``: the same envelope on the robot side (RSI's POSCORR and POSCORRMON).
- ``judge_insertion``: the tool's tip where the robot's reported poses, the true mount and the
  tool put it, against the scene's hole and wall (sim/tool.py): entry lateral error, depth,
  collision; the phases and the blind travel from the service's task.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fvs_rsi.analysis.plots import line_plot
from fvs_rsi.config import PoscorrLimits, Settings, revalidated
from fvs_rsi.control.insertion import Phase
from fvs_rsi.control.insertion_geometry import tip_in_hole
from fvs_rsi.pose import invert, pose_to_matrix
from fvs_rsi.service.bundled import DemoRun
from fvs_rsi.service.runner import Service
from sim.scene import scene_from_config
from sim.tool import Peg

# The demo's envelope when the config sets none: the scenario's path plus room to brake.
DEMO_POSCORR = PoscorrLimits(lower_m=(-1.2, -1.2, -1.2), upper_m=(1.2, 1.2, 1.2))


def insert_settings(settings: Settings) -> Settings:
    """``settings`` with the insertion task on; ConfigError (one line) if it cannot be."""
    data = settings.model_dump(exclude_unset=True)
    data["insertion"] = {**settings.insertion.model_dump(exclude_unset=True), "enabled": True}
    if "poscorr" not in settings.rsi.model_fields_set:
        data["rsi"] = {**data.get("rsi", {}), "poscorr": DEMO_POSCORR.model_dump()}
    return revalidated(data, "demo --insert")


def emulator_args(settings: Settings) -> list[str]:
    """The emulator's POSCORR limits (and its POSCORRMON beyond them) as the service's."""
    lim = settings.rsi.poscorr
    reach_mm = math.dist(lim.lower_m, lim.upper_m) * 1e3
    return [
        "--lower-lim-mm=" + ",".join(f"{v * 1e3:g}" for v in lim.lower_m),
        "--upper-lim-mm=" + ",".join(f"{v * 1e3:g}" for v in lim.upper_m),
        f"--mon-max-trans-mm={reach_mm:g}",
    ]


@dataclass(frozen=True, slots=True)
class InsertionSeries:
    """The true tip per cycle: time (s, service clock from the first record), lateral error
    (mm, tip to hole axis), axis error (deg), depth past the wall surface (m)."""

    t_s: np.ndarray
    lateral_mm: np.ndarray
    axis_deg: np.ndarray
    depth_m: np.ndarray


def judge_insertion(settings: Settings, demo: DemoRun) -> tuple[dict[str, Any], InsertionSeries]:
    """summary.json's "insertion" object (the issue's fields, from the truth where it can
    be), and the truth series it was computed from."""
    hook = demo.service.core.insertion
    if hook is None:
        raise ValueError("the run had no insertion task")
    records = list(demo.records)
    ins = settings.insertion
    t_cam_tool = ins.tool_matrix()
    mount = (settings.vision.synthetic.mount or settings.camera.mount).matrix()
    scene = scene_from_config(settings.vision.synthetic)
    t_world_hole = scene.t_world_hole()
    peg = Peg(ins.tool_radius_m)
    rows, collided = [], False
    for r in records:
        x, y, z, a, b, c = r.rist
        t_world_cam = pose_to_matrix(x * 1e-3, y * 1e-3, z * 1e-3, a, b, c) @ mount
        rows.append(tip_in_hole(invert(t_world_cam) @ t_world_hole, t_cam_tool))
        collided = collided or peg.collides(scene, t_world_cam @ t_cam_tool)
    t0 = records[0].t_s if records else 0.0
    truth = np.array(rows, dtype=float).reshape(-1, 3)
    series = InsertionSeries(
        np.array([r.t_s - t0 for r in records]), truth[:, 0] * 1e3, truth[:, 1], truth[:, 2]
    )
    end_s = records[-1].t_s if records else 0.0
    believed = hook.summary(end_s)
    entered = hook.machine.entered_s
    # From the first move in to Stop (or the run's end): what the tool did near the hole.
    span = np.zeros(len(records), dtype=bool)
    if Phase.INSERT in entered:
        stop_s = entered.get(Phase.DONE, math.inf)
        span = np.array([entered[Phase.INSERT] <= r.t_s <= stop_s for r in records])
    return {
        "result": believed["result"],
        "reason": believed["reason"],
        "depth_reached_m": _max(series.depth_m[span], 4),
        "entry_lateral_error_mm": _entry_lateral_mm(series),
        "max_lateral_error_mm": _max(series.lateral_mm[span], 3),
        "max_axis_error_deg": _max(series.axis_deg[span], 3),
        "blind_travel_m": believed["blind_travel_m"],
        "collided": collided,
        "time_s": believed["time_s"],
    }, series


class VisionOutage:
    """A camera outage while inserting, for the demo (``--vision-outage S``): from the first
    frame taken after the tip has moved ``after_m`` in, every frame for ``length_s`` (capture
    time) reaches the service as "nothing found", as a camera that lost the hole would report.
    The service rides it out blind on the BASE-fused estimate, or aborts past blind_max_m."""

    def __init__(self, length_s: float, after_m: float = 0.1) -> None:
        self.length_s = length_s
        self.after_m = after_m
        self.start_s: float | None = None
        self.frames = 0  # frames turned into "nothing found"

    def install(self, service: Service) -> None:
        core = service.core
        see = core.on_observation

        def on_observation(
            capture_time_s: float, found: bool, t_cam_hole: np.ndarray | None, quality: float
        ) -> str:
            hook = core.insertion
            moved_in = (
                hook is not None and hook.phase is Phase.INSERT and hook.path.s >= self.after_m
            )
            if self.start_s is None and moved_in:
                self.start_s = capture_time_s
            if self.start_s is not None and capture_time_s < self.start_s + self.length_s:
                self.frames += 1
                return see(capture_time_s, False, None, quality)
            return see(capture_time_s, found, t_cam_hole, quality)

        core.on_observation = on_observation  # type: ignore[method-assign]

    def summary(self, t0_s: float) -> dict[str, Any]:
        start = None if self.start_s is None else round(self.start_s - t0_s, 3)
        return {"start_s": start, "length_s": self.length_s, "frames_lost": self.frames}


def _entry_lateral_mm(series: InsertionSeries) -> float | None:
    """The lateral error where the tip first crosses the wall surface (interpolated)."""
    d = series.depth_m
    crossing = np.flatnonzero((d[1:] >= 0.0) & (d[:-1] < 0.0))
    if crossing.size == 0:
        return None
    k = int(crossing[0])
    s = -d[k] / (d[k + 1] - d[k])
    lat = series.lateral_mm
    return round(float(lat[k] + s * (lat[k + 1] - lat[k])), 3)


def _max(values: np.ndarray, nd: int) -> float | None:
    return round(float(values.max()), nd) if values.size else None


def plot_insertion(out: Path, series: InsertionSeries, title: str) -> list[Path]:
    """insertion_lateral.png and insertion_depth.png: the true tip over time."""
    return [
        line_plot(
            out / "insertion_lateral.png", f"{title}: lateral error (tip to hole axis)",
            series.t_s, {"lateral error": series.lateral_mm}, "lateral error (mm)", log=True,
        ),
        line_plot(
            out / "insertion_depth.png", f"{title}: tip depth past the wall surface",
            series.t_s, {"depth": series.depth_m * 1e3}, "depth (mm)",
        ),
    ]  # fmt: skip
