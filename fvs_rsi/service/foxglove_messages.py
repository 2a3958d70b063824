"""The live view's and the recording's messages, built from what the service knows (no I/O).

Channels (names fixed: layouts are built on them), with their Foxglove well-known schemas:

    /tf                  FrameTransforms  base→tcp, tcp→camera, camera→hole_measured,
                                          base→hole_fused, base→camera_goal (sim: base→hole_true)
    /hole                PoseInFrame      the fused hole pose, in base
    /depth               RawImage         16UC1 depth, mm, subsampled (vision/depth_tap.py)
    /depth/calibration   CameraCalibration  of that image
    /detection           ImageAnnotations the rim circle and centre the detector found
    /scene               SceneUpdate      the wall, the hole cylinder, the camera frustum, the goal
    /servo               JSON             e1..e5, error norm, step, supervisor state, vision age
    /rsi                 JSON             IPOC, late answers, robot Delay, answer time

Frames: ``base`` (robot BASE), ``tcp`` (what RIst reports), ``camera`` (optical: x right, y down,
z ahead), ``hole_*`` (z into the wall), ``camera_goal`` (where the camera is to end up).
Lengths in metres as Foxglove expects; the JSON channels name their units.
"""

from __future__ import annotations

import json

import numpy as np
from foxglove import Schema
from foxglove.messages import (
    CameraCalibration,
    CircleAnnotation,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    ImageAnnotations,
    LinePrimitive,
    LinePrimitiveLineType,
    Point2,
    Point3,
    PointsAnnotation,
    PointsAnnotationType,
    Pose,
    PoseInFrame,
    Quaternion,
    RawImage,
    SceneEntity,
    SceneUpdate,
    Timestamp,
    Vector3,
)

from fvs_rsi.quaternion import matrix_to_quaternion
from fvs_rsi.vision.intrinsics import Intrinsics

__all__ = [
    "JSON_SCHEMAS",
    "TOPICS",
    "calibration",
    "depth_image",
    "detection",
    "hole_pose",
    "scene",
    "timestamp",
    "transform",
    "transforms",
]

TOPICS = ("/tf", "/hole", "/depth", "/depth/calibration", "/detection", "/scene", "/servo", "/rsi")

_NUMBER_OR_NULL = {"type": ["number", "null"]}


def _json_schema(name: str, properties: dict[str, dict]) -> Schema:
    body = {"type": "object", "properties": properties}
    return Schema(name=name, encoding="jsonschema", data=json.dumps(body).encode())


JSON_SCHEMAS: dict[str, Schema] = {
    "/servo": _json_schema(
        "fvs_rsi.Servo",
        {
            **{f"e{k}_mm": _NUMBER_OR_NULL for k in range(1, 6)},
            "error_norm_mm": _NUMBER_OR_NULL,
            "step_mm": {"type": "number"},
            "step_deg": {"type": "number"},
            "state": {"type": "string"},
            "vision_age_s": _NUMBER_OR_NULL,
        },
    ),
    "/rsi": _json_schema(
        "fvs_rsi.Rsi",
        {
            "ipoc": {"type": "integer"},
            "packets": {"type": "integer"},
            "late": {"type": "integer"},
            "delay": {"type": ["integer", "null"]},
            "answer_us_max": {"type": "number"},
            "answer_us_last": {"type": "number"},
        },
    ),
}

_WALL = Color(r=0.6, g=0.6, b=0.65, a=0.5)
_HOLE = Color(r=1.0, g=0.5, b=0.0, a=0.9)
_CAMERA = Color(r=0.2, g=0.6, b=1.0, a=1.0)
_GOAL = Color(r=0.1, g=0.8, b=0.2, a=1.0)
_RIM = Color(r=1.0, g=0.2, b=0.1, a=1.0)
_WALL_THICKNESS_M = 0.02
_FRUSTUM_DEPTH_M = 0.3  # how far the drawn view cone reaches


def timestamp(t_ns: int) -> Timestamp:
    return Timestamp(sec=t_ns // 1_000_000_000, nsec=t_ns % 1_000_000_000)


def _parts(t: np.ndarray) -> tuple[Vector3, Quaternion]:
    x, y, z, w = matrix_to_quaternion(t[:3, :3])
    p = t[:3, 3]
    return Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])), Quaternion(x=x, y=y, z=z, w=w)


def _pose(t: np.ndarray) -> Pose:
    position, orientation = _parts(t)
    return Pose(position=position, orientation=orientation)


def transform(t_ns: int, parent: str, child: str, t: np.ndarray) -> FrameTransform:
    """``child`` in ``parent``: the 4x4 T_parent_child (m)."""
    translation, rotation = _parts(t)
    return FrameTransform(
        timestamp=timestamp(t_ns),
        parent_frame_id=parent,
        child_frame_id=child,
        translation=translation,
        rotation=rotation,
    )


def transforms(items: list[FrameTransform]) -> FrameTransforms:
    return FrameTransforms(transforms=items)


def hole_pose(t_ns: int, t_base_hole: np.ndarray) -> PoseInFrame:
    return PoseInFrame(timestamp=timestamp(t_ns), frame_id="base", pose=_pose(t_base_hole))


def depth_image(t_ns: int, depth_mm: np.ndarray) -> RawImage:
    h, w = depth_mm.shape
    return RawImage(
        timestamp=timestamp(t_ns),
        frame_id="camera",
        width=w,
        height=h,
        encoding="16UC1",
        step=2 * w,
        data=np.ascontiguousarray(depth_mm, dtype="<u2").tobytes(),
    )


def calibration(t_ns: int, k: Intrinsics) -> CameraCalibration:
    """Pinhole, no distortion: the D435 depth stream is rectified."""
    return CameraCalibration(
        timestamp=timestamp(t_ns),
        frame_id="camera",
        width=k.width,
        height=k.height,
        distortion_model="plumb_bob",
        D=[0.0] * 5,
        K=[k.fx, 0.0, k.ppx, 0.0, k.fy, k.ppy, 0.0, 0.0, 1.0],
        R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        P=[k.fx, 0.0, k.ppx, 0.0, 0.0, k.fy, k.ppy, 0.0, 0.0, 0.0, 1.0, 0.0],
    )


def detection(t_ns: int, rim_px: tuple[float, float, float] | None) -> ImageAnnotations:
    """The rim circle and a cross at its centre (empty when nothing was found)."""
    if rim_px is None:
        return ImageAnnotations()
    u, v, r = rim_px
    ts = timestamp(t_ns)
    arm = max(2.0, 0.3 * r)
    cross = [
        Point2(x=u - arm, y=v), Point2(x=u + arm, y=v), Point2(x=u, y=v - arm),
        Point2(x=u, y=v + arm),
    ]  # fmt: skip
    return ImageAnnotations(
        circles=[
            CircleAnnotation(
                timestamp=ts,
                position=Point2(x=u, y=v),
                diameter=2.0 * r,
                thickness=1.5,
                outline_color=_RIM,
                fill_color=Color(r=0.0, g=0.0, b=0.0, a=0.0),
            )
        ],
        points=[
            PointsAnnotation(
                timestamp=ts,
                type=PointsAnnotationType.LineList,
                points=cross,
                outline_color=_RIM,
                thickness=1.5,
            )
        ],
    )


def _frustum_lines(k: Intrinsics, depth_m: float, color: Color) -> LinePrimitive:
    """The view cone of a pinhole camera to ``depth_m``, in its own (optical) frame."""
    corners = [
        Point3(x=(u - k.ppx) / k.fx * depth_m, y=(v - k.ppy) / k.fy * depth_m, z=depth_m)
        for u, v in ((0, 0), (k.width, 0), (k.width, k.height), (0, k.height))
    ]
    origin = Point3(x=0.0, y=0.0, z=0.0)
    points = []
    for i, c in enumerate(corners):
        points += [origin, c, c, corners[(i + 1) % 4]]
    return LinePrimitive(
        type=LinePrimitiveLineType.LineList, thickness=2.0, scale_invariant=True,
        points=points, color=color,
    )  # fmt: skip


def scene(
    t_ns: int, wall_size_m: tuple[float, float], hole_radius_m: float, k: Intrinsics
) -> SceneUpdate:
    """Frame-locked entities: each moves with its frame as /tf updates it."""
    ts = timestamp(t_ns)
    behind = Pose(position=Vector3(z=_WALL_THICKNESS_M / 2), orientation=Quaternion(w=1.0))
    wall = CubePrimitive(
        pose=behind,
        size=Vector3(x=wall_size_m[0], y=wall_size_m[1], z=_WALL_THICKNESS_M),
        color=_WALL,
    )
    # The hole: a cylinder through the wall, a little longer so it shows on both faces.
    d = 2.0 * hole_radius_m
    hole = CylinderPrimitive(
        pose=behind,
        size=Vector3(x=d, y=d, z=1.5 * _WALL_THICKNESS_M),
        bottom_scale=1.0,
        top_scale=1.0,
        color=_HOLE,
    )

    cone = _frustum_lines(k, _FRUSTUM_DEPTH_M, _CAMERA)
    goal_cone = _frustum_lines(k, _FRUSTUM_DEPTH_M, _GOAL)
    return SceneUpdate(
        entities=[
            SceneEntity(
                frame_id="hole_fused", id="wall", cubes=[wall], timestamp=ts, frame_locked=True
            ),
            SceneEntity(
                frame_id="hole_fused", id="hole", cylinders=[hole], timestamp=ts, frame_locked=True
            ),
            SceneEntity(
                frame_id="camera", id="frustum", lines=[cone], timestamp=ts, frame_locked=True
            ),
            SceneEntity(
                frame_id="camera_goal",
                id="goal",
                lines=[goal_cone],
                timestamp=ts,
                frame_locked=True,
            ),
        ]
    )
