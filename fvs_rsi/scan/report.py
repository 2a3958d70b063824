"""The scan's files: DIR/scan.csv (one row per viewpoint) and DIR/summary.json.

scan.csv columns: d_m, l_m, theta_deg, phi_deg (the viewpoint), attempts, found (successful
attempts), success_rate (found / attempts), mean_quality (the detector's score over the attempts
that detected a hole), position_error_mm / position_error_max_mm (mean and largest distance of
the measured hole centre from the true one over the successful attempts), axis_error_deg /
axis_error_max_deg (likewise the angle between the measured and the true hole axis), in_view
(share of the attempts in which the true hole's whole rim was in the image). An empty cell means
"not known": no attempt detected a hole, or there is no ground truth (a real cell).

summary.json: "viewpoints" (how many), "found_viewpoints" (success rate >= min_success),
"seen_viewpoints" (found at least once), "recommended" ({"d_m": [lo, hi], "l_m": [..],
"theta_deg": [..], "phi_deg": [..]} or null, see recommend.py), "recommended_viewpoints",
"target" (the [target] table to servo to: the middle of the recommended box, or null), and how
the scan was run.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fvs_rsi.scan.attempts import ViewpointResult
from fvs_rsi.scan.grid import AXES
from fvs_rsi.scan.recommend import Recommendation, reliable

COLUMNS = (
    *AXES,
    "attempts",
    "found",
    "success_rate",
    "mean_quality",
    "position_error_mm",
    "position_error_max_mm",
    "axis_error_deg",
    "axis_error_max_deg",
    "in_view",
)


def _cell(value: float | None, digits: int) -> str:
    if value is None or not math.isfinite(value):
        return ""
    return f"{value:.{digits}f}"


def result_row(r: ViewpointResult) -> list[str | int]:
    vp = r.viewpoint
    return [
        f"{vp.d_m:g}",
        f"{vp.l_m:g}",
        f"{vp.theta_deg:g}",
        f"{vp.phi_deg:g}",
        r.attempts,
        r.found,
        _cell(r.success_rate, 3),
        _cell(r.mean_quality, 3),
        _cell(r.position_error_mm, 2),
        _cell(r.position_error_max_mm, 2),
        _cell(r.axis_error_deg, 3),
        _cell(r.axis_error_max_deg, 3),
        _cell(r.in_view, 3),
    ]


def write_csv(path: Path, results: Sequence[ViewpointResult]) -> None:
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(COLUMNS)
        writer.writerows(result_row(r) for r in results)


def summary_dict(
    results: Sequence[ViewpointResult],
    recommendation: Recommendation | None,
    min_success: float,
    **run_info: Any,
) -> dict[str, Any]:
    target = None
    if recommendation is not None:
        t = recommendation.target_viewpoint.target()
        target = {k: round(v, 4) + 0.0 for k, v in t.model_dump().items()}
    return {
        "viewpoints": len(results),
        "found_viewpoints": sum(reliable(r, min_success) for r in results),
        "seen_viewpoints": sum(r.found > 0 for r in results),
        "min_success": min_success,
        "recommended": recommendation.ranges if recommendation is not None else None,
        "recommended_viewpoints": recommendation.viewpoints if recommendation else 0,
        "recommended_mean_success": (
            round(recommendation.mean_success, 4) if recommendation else None
        ),
        "target": target,
        **run_info,
    }


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    path.write_text(json.dumps(summary, indent=2) + "\n")


def target_toml(summary: dict[str, Any]) -> str | None:
    """The suggested [target] table as TOML text, ready to paste into the config."""
    target = summary.get("target")
    if target is None:
        return None
    units = {"x": "m", "y": "m", "z": "m", "b": "deg", "c": "deg"}
    lines = ["[target]                  # fvs-rsi scan: the middle of the recommended ranges"]
    lines += [f"{k} = {v:<22}# {units[k]}" for k, v in target.items()]
    return "\n".join(lines) + "\n"
