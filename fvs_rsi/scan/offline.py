"""The offline scan: every viewpoint rendered by a camera model and run through the detector.

No robot: the camera is put exactly at each viewpoint (T_base_cam = T_base_hole · T_hole_cam)
and asked for ``frames`` fresh frames, each a separate detection attempt (no previous estimate
is handed to the detector, so the attempts are independent). The camera model comes from the
composition root (the synthetic D435 lives in sim): a picklable callable, run in the worker
processes. Each viewpoint's frames are seeded from (seed, viewpoint index), so the results do
not depend on how the viewpoints are shared out between processes.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Protocol, TypeVar

import numpy as np

from fvs_rsi.child_lifetime import die_with_parent
from fvs_rsi.scan.attempts import ViewpointResult, judge_attempt, summarise
from fvs_rsi.scan.grid import Grid, Viewpoint
from fvs_rsi.vision.detector import detect_hole
from fvs_rsi.vision.intrinsics import Intrinsics

# The hole frame's x axis is this base direction ("down") projected onto the wall
# (paper-notes.md); the detector is told where it points in the camera frame.
_BASE_DOWN = np.array([0.0, 0.0, -1.0])


class TruthFrame(Protocol):
    """A depth frame with its ground truth (sim.d435.SyntheticFrame is one)."""

    depth: np.ndarray
    depth_units_m: float
    intrinsics: Intrinsics
    hole_visible: bool

    @property
    def t_cam_hole(self) -> np.ndarray | None: ...


_Frame_co = TypeVar("_Frame_co", bound=TruthFrame, covariant=True)


class ViewpointCamera(Protocol[_Frame_co]):
    """``count`` fresh frames seen from ``t_base_cam`` (metres), deterministic for ``seed``."""

    def __call__(self, t_base_cam: np.ndarray, count: int, seed: int) -> Sequence[_Frame_co]: ...


ResultCallback = Callable[[int, ViewpointResult], None]


def viewpoint_seed(seed: int, index: int) -> int:
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def measure_viewpoint(
    camera: ViewpointCamera,
    viewpoint: Viewpoint,
    t_base_hole: np.ndarray,
    frames: int,
    min_quality: float,
    seed: int,
) -> ViewpointResult:
    t_base_cam = t_base_hole @ viewpoint.t_hole_cam()
    reference = t_base_cam[:3, :3].T @ _BASE_DOWN
    attempts = []
    for frame in camera(t_base_cam, frames, seed):
        det = detect_hole(
            frame.depth, frame.intrinsics, reference, depth_units_m=frame.depth_units_m
        )
        attempts.append(
            judge_attempt(
                det.found, det.score, det.t_cam_hole, min_quality, frame.t_cam_hole,
                frame.hole_visible,
            )
        )  # fmt: skip
    return summarise(viewpoint, attempts)


def run_offline(
    grid: Grid,
    camera: ViewpointCamera,
    t_base_hole: np.ndarray,
    frames: int,
    min_quality: float,
    seed: int = 0,
    processes: int = 2,
    on_result: ResultCallback | None = None,
) -> list[ViewpointResult]:
    """Results in grid order. ``processes`` > 1: that many spawned worker processes (the
    detector is CPU-bound numpy, so threads would not help); 1: all in this process."""
    viewpoints = grid.viewpoints()
    results: list[ViewpointResult | None] = [None] * len(viewpoints)

    def done(index: int, result: ViewpointResult) -> None:
        results[index] = result
        if on_result is not None:
            on_result(index, result)

    jobs = [
        (camera, vp, t_base_hole, frames, min_quality, viewpoint_seed(seed, i))
        for i, vp in enumerate(viewpoints)
    ]
    if processes <= 1:
        for i, job in enumerate(jobs):
            done(i, measure_viewpoint(*job))
    else:
        # Workers that die with this process: a pool's worker waits for its next job for ever
        # (it holds the job queue's write end itself), so a scan killed mid-way left them all.
        # Spawned from this thread, in submit (the kernel's "parent": child_lifetime).
        with ProcessPoolExecutor(
            processes,
            mp_context=mp.get_context("spawn"),
            initializer=die_with_parent,
            initargs=(os.getpid(),),
        ) as pool:
            futures = {pool.submit(measure_viewpoint, *job): i for i, job in enumerate(jobs)}
            try:
                for future in as_completed(futures):
                    done(futures[future], future.result())
            except BaseException:
                for future in futures:
                    future.cancel()
                raise
    return [r for r in results if r is not None]
