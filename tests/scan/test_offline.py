"""fvs_rsi.scan.offline against the synthetic D435: found in view, 0 % out of view, repeatable."""

import os
from multiprocessing.connection import Connection

import pytest

from fvs_rsi.config import VisionConfig
from fvs_rsi.scan.grid import Grid, Viewpoint
from fvs_rsi.scan.offline import measure_viewpoint, run_offline
from sim.scan_cell import SyntheticViewpointCamera
from tests.helpers import descendants, survivors_of_a_killed_parent, tell_pids

CAMERA = SyntheticViewpointCamera(VisionConfig())
HOLE = CAMERA.t_base_hole()


def test_hole_in_view_is_found_and_measured_against_the_truth() -> None:
    r = measure_viewpoint(CAMERA, Viewpoint(0.6, 0.15, 10.0, -10.0), HOLE, 4, 0.5, seed=3)
    assert (r.attempts, r.in_view) == (4, 1.0)
    assert r.success_rate >= 0.75  # an invalid patch may cover the rim once
    assert r.mean_quality > 0.5
    assert r.position_error_max_mm < 3.0 and r.axis_error_max_deg < 1.0


@pytest.mark.parametrize(
    "vp",
    [
        Viewpoint(0.6, 0.45, 20.0, 0.0),  # the hole 57° off the optical axis, the FOV is ±45°
        Viewpoint(0.9, 0.0, 0.0, 40.0),  # looking over it (vertical FOV ±29°)
    ],
)
def test_hole_out_of_view_reports_zero(vp: Viewpoint) -> None:
    r = measure_viewpoint(CAMERA, vp, HOLE, 3, 0.5, seed=1)
    assert (r.attempts, r.found, r.success_rate, r.in_view) == (3, 0, 0.0, 0.0)
    assert r.position_error_mm is None


def test_results_do_not_depend_on_the_number_of_processes() -> None:
    grid = Grid((0.6, 0.9), (0.15,), (0.0,), (0.0,))
    one = run_offline(grid, CAMERA, HOLE, 2, 0.5, seed=5, processes=1)
    seen = []
    two = run_offline(
        grid, CAMERA, HOLE, 2, 0.5, seed=5, processes=2, on_result=lambda i, r: seen.append(i)
    )
    assert one == two and sorted(seen) == [0, 1]
    assert [r.viewpoint for r in one] == grid.viewpoints()


def _long_scan(conn: Connection) -> None:
    grid = Grid((0.6, 0.7, 0.8, 0.9), (0.0, 0.15), (0.0, 10.0), (0.0, 10.0))  # 32 viewpoints

    def first_done(_index: int, _result: object) -> None:  # the pool is working: its workers
        tell_pids(conn, sorted(descendants(os.getpid())))

    run_offline(grid, CAMERA, HOLE, 50, 0.5, processes=2, on_result=first_done)


def test_a_killed_scan_leaves_no_pool_worker_behind() -> None:
    # A pool's worker waits for its next job for ever (it holds the job queue's write end
    # itself): SIGKILL the scan mid-way, and its two workers must go with it.
    assert survivors_of_a_killed_parent(_long_scan) == set()
