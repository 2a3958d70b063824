"""fvs_rsi.scan.report: scan.csv, summary.json and the [target] snippet."""

import csv
import json
import tomllib

import pytest

from fvs_rsi.config import TargetConfig
from fvs_rsi.control.features import desired_transform
from fvs_rsi.scan.attempts import ViewpointResult
from fvs_rsi.scan.grid import Grid, Viewpoint
from fvs_rsi.scan.recommend import recommend
from fvs_rsi.scan.report import COLUMNS, summary_dict, target_toml, write_csv, write_summary

GRID = Grid((0.6, 0.9), (0.0, 0.15), (0.0,), (0.0,))


def results(found: tuple[int, ...]) -> list[ViewpointResult]:
    return [
        ViewpointResult(vp, 10, k, 0.97 if k else None, 0.5 if k else None, 0.9 if k else None,
                        0.05 if k else None, 0.1 if k else None, 1.0)
        for vp, k in zip(GRID.viewpoints(), found, strict=True)
    ]  # fmt: skip


def test_csv_has_one_row_per_viewpoint_and_empty_cells_for_unknowns(tmp_path) -> None:
    rs = results((10, 9, 0, 3))
    write_csv(tmp_path / "scan.csv", rs)
    with (tmp_path / "scan.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == COLUMNS
    assert len(rows) == 4
    assert rows[1] == {
        "d_m": "0.6", "l_m": "0.15", "theta_deg": "0", "phi_deg": "0", "attempts": "10",
        "found": "9", "success_rate": "0.900", "mean_quality": "0.970",
        "position_error_mm": "0.50", "position_error_max_mm": "0.90", "axis_error_deg": "0.050",
        "axis_error_max_deg": "0.100", "in_view": "1.000",
    }  # fmt: skip
    assert rows[2]["mean_quality"] == "" and rows[2]["position_error_mm"] == ""


def test_summary_counts_and_recommends(tmp_path) -> None:
    rs = results((10, 9, 0, 3))
    rec = recommend(GRID, rs, 0.9)
    s = summary_dict(rs, rec, 0.9, mode="offline")
    assert s["viewpoints"] == 4 and s["found_viewpoints"] == 2 and s["seen_viewpoints"] == 3
    assert s["recommended"] == {
        "d_m": [0.6, 0.6], "l_m": [0.0, 0.15], "theta_deg": [0.0, 0.0], "phi_deg": [0.0, 0.0]
    }  # fmt: skip
    assert s["recommended_viewpoints"] == 2 and s["mode"] == "offline"
    write_summary(tmp_path / "summary.json", s)
    assert json.loads((tmp_path / "summary.json").read_text()) == s


def test_no_recommendation_is_null() -> None:
    s = summary_dict(results((0, 0, 5, 0)), None, 0.9)
    assert s["recommended"] is None and s["target"] is None and target_toml(s) is None


def test_target_snippet_is_a_valid_target_table_for_the_box_middle() -> None:
    rs = results((10, 10, 10, 10))
    s = summary_dict(rs, recommend(GRID, rs, 0.9), 0.9)
    table = tomllib.loads(target_toml(s))["target"]
    target = TargetConfig(**table)
    middle = Viewpoint(0.6, 0.0, 0.0, 0.0)  # lower middle of two values
    assert desired_transform(target) == pytest.approx(middle.t_cam_hole(), abs=1e-4)
