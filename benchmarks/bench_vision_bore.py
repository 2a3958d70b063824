"""The rim fit's centre error along the bore's far side and across it, at 0.6 m (prints a table).

Seen obliquely, a thick wall shows its bore on the rim's far side (where the line of sight runs on
along the wall), and the rim model's bore term s·max(0, cos(θ − θ_far)) takes it out
(vision/rim_circle.py). What s is off moves the centre along the far side, not across it, so the
error split that way tells the bore's share from the rest. Each view is bench_vision's (the
camera on the hole's axis, up to 0.15 of the distance sideways, tilted by the cell's tilt, rolled
±20°); the rim fit's and the area fit's centre are recorded where the detector combines them
(bench_vision_xbias's recorder), for the candidate it reports. The far side is the truth's: the
hole centre's direction from the camera, less its part along the hole's axis.

    python benchmarks/bench_vision_bore.py                    # 30 views a cell, seeds 2 and 3
    python benchmarks/bench_vision_bore.py --thickness 0.02   # a 20 mm wall (default 10 mm)
"""

from __future__ import annotations

import argparse

import numpy as np
from bench_vision import MIN_QUALITY, SETS, T_WORLD_HOLE, view
from bench_vision_xbias import _recording_cross_check, _seen

import fvs_rsi.vision.detector as detector
from fvs_rsi.pose import invert
from fvs_rsi.vision.detector import DetectorParams, detect_hole
from sim.d435 import SyntheticD435
from sim.scene import BASE_DOWN, single_hole_scene


def cell(
    name: str, radius_m: float, tilt_deg: float, args: argparse.Namespace, seed: int
) -> np.ndarray:
    """Per confident find (mm): the reported, rim and area centre's error, the rim's and the
    area's along the far side (signed, + = towards it) and the rim's across it and along it
    (both unsigned)."""
    arts = SETS[name]
    rng = np.random.default_rng(seed)
    cam = SyntheticD435(artifacts=arts.artifacts, seed=seed)
    scene = single_hole_scene(
        T_WORLD_HOLE,
        radius_m,
        back_wall_m=arts.back_wall_m,
        back_wall_tilt_deg=arts.back_tilt_deg,
        thickness_m=args.thickness,
    )
    params = DetectorParams(expected_radius_m=radius_m)
    rows = []
    for _ in range(args.views):
        pose = view(rng, args.dist, tilt_deg)
        frame = cam.render(scene, pose)
        if not frame.hole_visible or frame.t_cam_hole is None:
            continue
        _seen.clear()
        ref = invert(pose)[:3, :3] @ np.array(BASE_DOWN)
        det = detect_hole(frame.depth, frame.intrinsics, ref, params=params)
        if not det.found or det.score < MIN_QUALITY or det.t_cam_hole is None or not _seen:
            continue
        reported = det.t_cam_hole[:3, 3]
        rim, area, _ = min(_seen, key=lambda s: float(np.linalg.norm(s[2] - reported)))
        truth, axis = frame.t_cam_hole[:3, 3], frame.t_cam_hole[:3, 2]
        lateral = truth - (truth @ axis) * axis
        far = lateral / max(float(np.linalg.norm(lateral)), 1e-12)
        across = np.cross(axis, far)
        e_rim = rim - truth
        e_area = (area - truth) if area is not None else np.full(3, np.nan)
        rows.append(
            (
                np.linalg.norm(reported - truth),
                np.linalg.norm(e_rim),
                np.linalg.norm(e_area),
                e_rim @ far,
                e_area @ far,
                abs(e_rim @ across),
                abs(e_rim @ far),
            )
        )
    return np.array(rows, dtype=float).reshape(-1, 7) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--views", type=int, default=30, help="views per cell and seed")
    parser.add_argument("--seeds", default="2,3", help="comma-separated seeds")
    parser.add_argument("--dist", type=float, default=0.6, help="camera distance, m")
    parser.add_argument("--thickness", type=float, default=0.01, help="the wall's, m")
    parser.add_argument("--sets", default="realistic,nothing_behind,behind_tilted")
    args = parser.parse_args()
    names = args.sets.split(",")
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError:
        parser.error("--seeds must be integers separated by commas")
    if args.views < 1 or args.dist <= 0.0 or not 0.0 <= args.thickness < 0.5:
        parser.error("--views >= 1, --dist > 0 and --thickness in [0, 0.5) m")
    if any(n not in SETS for n in names):
        parser.error(f"--sets from {', '.join(SETS)}")
    detector.cross_check = _recording_cross_check
    print(
        "| artifacts | radius mm | tilt deg | confident | median mm: reported / rim / area | "
        "rim along far, signed / unsigned / across | area along far, signed |"
    )
    print("|---|---|---|---|---|---|---|")
    for name in names:
        every = []
        for radius_m in (0.01, 0.02, 0.05):
            for tilt_deg in (0.0, 20.0):
                r = np.concatenate([cell(name, radius_m, tilt_deg, args, s) for s in seeds])
                every.append(r)
                if len(r) == 0:
                    print(f"| {name} | {radius_m * 1e3:.0f} | {tilt_deg:.0f} | 0 | - | - | - |")
                    continue
                m = np.nanmedian(r, axis=0)
                print(
                    f"| {name} | {radius_m * 1e3:.0f} | {tilt_deg:.0f} | {len(r)} | "
                    f"{m[0]:.2f} / {m[1]:.2f} / {m[2]:.2f} | {m[3]:+.2f} / {m[6]:.2f} / "
                    f"{m[5]:.2f} | {m[4]:+.2f} |"
                )
        r = np.concatenate(every)
        if len(r):
            m = np.nanmedian(r, axis=0)
            print(
                f"| {name} | all | all | {len(r)} | {m[0]:.2f} / {m[1]:.2f} / {m[2]:.2f} | "
                f"{m[3]:+.2f} / {m[6]:.2f} / {m[5]:.2f} | {m[4]:+.2f} |"
            )


if __name__ == "__main__":
    main()
