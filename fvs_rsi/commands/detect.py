"""Find the hole in one depth image or recording; print the result as one JSON object.

FILE is a 16-bit PNG or a .npy depth image (integers in --depth-units, or floats in metres), or a
.db3/.bag recording (its first frame or frame N; intrinsics and depth units from the recording).
Without --intrinsics an 848x480 image is taken to be from a nominal D435 (fx = fy = 425 px,
principal point at the centre). The pose is in the camera frame (x right, y down, z forward):
position_m = the hole centre on the wall surface, axis = the hole frame's z (into the wall),
x_axis = the reference direction projected onto the wall.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from fvs_rsi.commands import CommandError
from fvs_rsi.files import (
    MAX_IMAGE_BYTES,
    MAX_RECORDING_BYTES,
    MAX_TEXT_BYTES,
    FileRefused,
    check_regular,
    read_bounded,
    read_npy,
    read_png,
)
from fvs_rsi.vision.detector import HoleDetection, detect_hole
from fvs_rsi.vision.intrinsics import D435_848X480, Intrinsics
from fvs_rsi.vision.playback import RECORDING_SUFFIXES, read_recorded_frame

_IMAGE_SUFFIXES = (".png", ".npy")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, metavar="FILE", help=".png (16-bit), .npy, .db3 or .bag")
    parser.add_argument(
        "--intrinsics", type=Path, metavar="FILE.json",
        help='{"width", "height", "fx", "fy", "ppx", "ppy"} (images only)',
    )  # fmt: skip
    parser.add_argument(
        "--depth-units", type=float, default=None, metavar="M",
        help="metres per depth count of an integer image (default 0.001)",
    )  # fmt: skip
    parser.add_argument(
        "--reference-dir", default="0,1,0", metavar="X,Y,Z",
        help="camera-frame direction that fixes the hole's x axis (default 0,1,0: image down)",
    )  # fmt: skip
    parser.add_argument(
        "--frame", type=int, default=None, metavar="N", help="frame of a recording (default 0)"
    )


def run(args: argparse.Namespace) -> int:
    reference = _reference_dir(args.reference_dir)
    depth, units, intrinsics = _load(args)
    t0 = time.perf_counter()
    try:
        det = detect_hole(depth, intrinsics, reference, depth_units_m=units)
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    elapsed_ms = (time.perf_counter() - t0) * 1e3
    print(json.dumps(_result(det, elapsed_ms, intrinsics), allow_nan=False))
    return 0


def _reference_dir(text: str) -> np.ndarray:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    vec = np.array(values)
    if vec.shape != (3,) or not np.all(np.isfinite(vec)) or not np.any(vec):
        raise CommandError(f"--reference-dir must be three numbers x,y,z, not all 0 (got {text!r})")
    return vec


def _load(args: argparse.Namespace) -> tuple[np.ndarray, float, Intrinsics]:
    path: Path = args.file
    suffix = path.suffix.lower()
    if suffix not in _IMAGE_SUFFIXES + RECORDING_SUFFIXES:
        raise CommandError(f"{path}: not a .png, .npy, .db3 or .bag file")
    try:
        check_regular(
            path, MAX_RECORDING_BYTES if suffix in RECORDING_SUFFIXES else MAX_IMAGE_BYTES
        )
    except FileRefused as exc:
        raise CommandError(str(exc)) from None
    if suffix in RECORDING_SUFFIXES:
        if args.intrinsics is not None or args.depth_units is not None:
            raise CommandError("a recording carries its own intrinsics and depth units")
        try:
            frame = read_recorded_frame(path, 0 if args.frame is None else args.frame)
        except ValueError as exc:
            raise CommandError(str(exc)) from None
        return frame.depth, frame.depth_units_m, frame.intrinsics
    if args.frame is not None:
        raise CommandError("--frame is for recordings (.db3, .bag)")
    units = 0.001 if args.depth_units is None else args.depth_units
    if not (math.isfinite(units) and units > 0.0):
        raise CommandError("--depth-units must be a positive number of metres")
    depth = _read_png(path) if suffix == ".png" else _read_npy(path)
    intrinsics = _intrinsics(args.intrinsics, depth.shape)
    return depth, units, intrinsics


def _read_png(path: Path) -> np.ndarray:
    try:
        depth = read_png(path, ("I;16", "I;16B", "I;16L", "I"))
    except FileRefused as exc:
        raise CommandError(str(exc)) from None
    if depth.min(initial=0) < 0 or depth.max(initial=0) > 65535:
        raise CommandError(f"{path}: depth values outside 0..65535")
    return depth.astype(np.uint16)


def _read_npy(path: Path) -> np.ndarray:
    try:
        depth = read_npy(path)  # header (shape, dtype) checked before the array is allocated
    except FileRefused as exc:
        raise CommandError(str(exc)) from None
    if np.issubdtype(depth.dtype, np.integer):
        if depth.size and (depth.min() < 0 or depth.max() > 65535):
            raise CommandError(f"{path}: integer depth outside 0..65535")
        return depth.astype(np.uint16)
    if np.issubdtype(depth.dtype, np.floating):
        return depth.astype(np.float32)
    raise CommandError(f"{path}: depth must be integers or floats (metres), not {depth.dtype}")


def _intrinsics(path: Path | None, shape: tuple[int, ...]) -> Intrinsics:
    h, w = shape
    if path is None:
        if (w, h) != (D435_848X480.width, D435_848X480.height):
            raise CommandError(f"image is {w}x{h}: give --intrinsics (only 848x480 has a default)")
        return D435_848X480
    try:
        data = json.loads(read_bounded(path, MAX_TEXT_BYTES))
        intr = Intrinsics.from_mapping(data)
    except FileRefused as exc:
        raise CommandError(f"cannot read intrinsics: {exc}") from None
    except json.JSONDecodeError as exc:
        raise CommandError(f"{path}: not valid JSON: {exc}") from None
    except ValueError as exc:
        raise CommandError(f"{path}: {exc}") from None
    if (intr.width, intr.height) != (w, h):
        raise CommandError(f"intrinsics are for {intr.width}x{intr.height}, the image is {w}x{h}")
    return intr


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _result(det: HoleDetection, elapsed_ms: float, intrinsics: Intrinsics) -> dict:
    t = det.t_cam_hole
    q = det.quality
    quality = None
    if q is not None:
        quality = {
            "score": det.score,
            "plane_inliers": q.plane_inliers,
            "plane_rms_m": _finite(q.plane_rms_m),
            "rim_fraction": q.rim_fraction,
            "circle_residual_m": _finite(q.circle_residual_m),
            "rim_points": q.rim_points,
            "selection": det.selection,
            "candidates": det.candidates,
        }
    return {
        "found": det.found,
        "reason": det.reason,
        "position_m": t[:3, 3].tolist() if t is not None else None,
        "axis": t[:3, 2].tolist() if t is not None else None,
        "x_axis": t[:3, 0].tolist() if t is not None else None,
        "radius_m": det.radius_m,
        "quality": quality,
        "time_ms": round(elapsed_ms, 3),
        "intrinsics": intrinsics.to_dict(),
    }
