"""Where the hole centre's camera-x bias comes from: the rim fit's, the area fit's and the reported
centre against the truth, in camera x and y, per distance, radius and artifact set (prints a table).

Camera x is image right, the direction of the stereo baseline (the right imager sits 50 mm to +x
of the left one, whose view the depth image is): the stereo shadow falls inside a hole's
image-right rim only, so what the shadow does to either fit shows in x, not in y. Each view is
bench_vision's (the camera on the hole's axis, up to 0.15 of the distance sideways, rolled ±20°,
here not tilted); the two estimates are taken where the detector combines them
(vision/cross_check.py), for the candidate it reports. The artifact sets knock one artifact out
of the realistic one at a time, which tells which of them the bias needs:

- ``realistic``: sim.d435.REALISTIC, a back wall 0.5 m behind;
- ``no_flying``, ``no_shadow``, ``no_dropouts``: without mixed pixels, the stereo occlusion, the
  rim dropouts;
- ``across_shadow``: mixed pixels beside the shadow span the wall to the surface behind
  (DepthArtifacts.mixed_across_shadow).

    python benchmarks/bench_vision_xbias.py              # 40 views a cell, about 30 s
    python benchmarks/bench_vision_xbias.py --views 100 --seed 2
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from typing import Any

import numpy as np
from bench_vision import MIN_QUALITY, T_WORLD_HOLE, view

import fvs_rsi.vision.detector as detector
from fvs_rsi.pose import invert
from fvs_rsi.vision.cross_check import CrossCheck
from fvs_rsi.vision.detector import DetectorParams, detect_hole
from sim.d435 import REALISTIC, DepthArtifacts, SyntheticD435
from sim.scene import BASE_DOWN, single_hole_scene

SETS = {
    "realistic": REALISTIC,
    "no_flying": replace(REALISTIC, flying_pixel_share=(0.0, 0.0)),
    "no_shadow": replace(REALISTIC, stereo_occlusion=False),
    "no_dropouts": replace(REALISTIC, rim_dropout_max=0.0),
    "across_shadow": replace(REALISTIC, mixed_across_shadow=True),
}
CELLS = (
    (0.45, 0.02),
    (0.55, 0.02),
    (0.6, 0.01),
    (0.85, 0.02),
    (1.1, 0.01),
    (1.1, 0.02),
    (1.2, 0.01),
)

# (rim centre, area centre or None, reported centre) of each candidate the detector combined.
_seen: list[tuple[np.ndarray, np.ndarray | None, np.ndarray]] = []
_cross_check = detector.cross_check


def _recording_cross_check(*args: Any) -> CrossCheck:
    """vision/cross_check.cross_check itself (its arguments passed on as they come), its two
    estimates (the rim fit's and the area fit's centre, the first and third) and its answer
    kept."""
    out = _cross_check(*args)
    rim_centre, area_centre = args[0], args[2]
    _seen.append((np.array(rim_centre), None if area_centre is None else np.array(area_centre),
                  np.array(out.centre)))  # fmt: skip
    return out


def cell(
    artifacts: DepthArtifacts, dist_m: float, radius_m: float, views: int, seed: int
) -> np.ndarray:
    """Per found view: rim x, y, area x, y, reported x, y (mm, estimate − truth), confident."""
    rng = np.random.default_rng(seed)
    cam = SyntheticD435(artifacts=artifacts, seed=seed)
    scene = single_hole_scene(T_WORLD_HOLE, radius_m, back_wall_m=0.5)
    params = DetectorParams(expected_radius_m=radius_m)
    rows = []
    for _ in range(views):
        pose = view(rng, dist_m, 0.0)
        frame = cam.render(scene, pose)
        if not frame.hole_visible or frame.t_cam_hole is None:
            continue
        ref = invert(pose)[:3, :3] @ np.array(BASE_DOWN)
        _seen.clear()
        det = detect_hole(frame.depth, frame.intrinsics, ref, params=params)
        if not det.found or det.t_cam_hole is None or not _seen:
            continue
        reported = det.t_cam_hole[:3, 3]
        rim, area, _ = min(_seen, key=lambda s: float(np.linalg.norm(s[2] - reported)))
        truth = frame.t_cam_hole[:3, 3]
        area_xy = (area - truth)[:2] if area is not None else np.full(2, np.nan)
        rows.append(
            (*(rim - truth)[:2], *area_xy, *(reported - truth)[:2], det.score >= MIN_QUALITY)
        )
    return np.array(rows, dtype=float).reshape(-1, 7) * np.array([1e3] * 6 + [1.0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--views", type=int, default=40, help="views per cell")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--sets", default=",".join(SETS), help="comma-separated artifact sets")
    args = parser.parse_args()
    names = args.sets.split(",")
    if args.views < 1 or any(n not in SETS for n in names):
        parser.error(f"--views must be >= 1 and --sets from {', '.join(SETS)}")
    detector.cross_check = _recording_cross_check
    print(
        "| artifacts | distance m | radius mm | found / confident | median x, y mm: rim fit | "
        "area fit | reported | reported median abs mm |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name in names:
        for dist_m, radius_m in CELLS:
            r = cell(SETS[name], dist_m, radius_m, args.views, args.seed)
            if len(r) == 0:
                print(f"| {name} | {dist_m:.2f} | {radius_m * 1e3:.0f} | 0 / 0 | - | - | - | - |")
                continue
            m = np.nanmedian(r[:, :6], axis=0)
            abs_mm = float(np.median(np.hypot(r[:, 4], r[:, 5])))
            print(
                f"| {name} | {dist_m:.2f} | {radius_m * 1e3:.0f} | {len(r)} / "
                f"{int(r[:, 6].sum())} | {m[0]:+.2f}, {m[1]:+.2f} | {m[2]:+.2f}, {m[3]:+.2f} | "
                f"{m[4]:+.2f}, {m[5]:+.2f} | {abs_mm:.2f} |"
            )


if __name__ == "__main__":
    main()
