"""The camera side: the hole detector, the depth sources (RealSense, playback, a software
device), and the worker process that hands observations to the service."""

from fvs_rsi._lazy import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "detector": ("DetectorParams", "HoleDetection", "HoleQuality", "detect_hole"),
        "frames": ("CameraPose", "DepthFrame", "FrameSource"),
        "hole_frame": ("ReferenceParallelError", "hole_frame"),
        "intrinsics": ("Intrinsics", "nominal_d435"),
        "observation": ("HoleObservation",),
        "worker": ("VisionWorker",),
    },
)
