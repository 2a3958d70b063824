"""The camera side: the hole detector, the depth sources (RealSense, playback, a software
device), and the worker process that hands observations to the service."""

from fvs_rsi._lazy import lazy_exports

_EXPORTS = {
    "DetectorParams": "fvs_rsi.vision.detector",
    "HoleDetection": "fvs_rsi.vision.detector",
    "HoleQuality": "fvs_rsi.vision.detector",
    "detect_hole": "fvs_rsi.vision.detector",
    "CameraPose": "fvs_rsi.vision.frames",
    "DepthFrame": "fvs_rsi.vision.frames",
    "FrameSource": "fvs_rsi.vision.frames",
    "ReferenceParallelError": "fvs_rsi.vision.hole_frame",
    "hole_frame": "fvs_rsi.vision.hole_frame",
    "Intrinsics": "fvs_rsi.vision.intrinsics",
    "nominal_d435": "fvs_rsi.vision.intrinsics",
    "HoleObservation": "fvs_rsi.vision.observation",
    "VisionWorker": "fvs_rsi.vision.worker",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
