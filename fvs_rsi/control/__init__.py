"""The servo and what guards it, pure: features and the Jacobian, the step limiter, pose
fusion, the supervisor, and the camera step as the robot's RKorr. No clock, no I/O."""

from fvs_rsi._lazy import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "correction": ("camera_step_to_rkorr",),
        "features": ("FeaturePoints", "desired_transform", "error_vector"),
        "fusion": ("FusedPose", "Fusion", "PoseHistory"),
        "jacobian": ("jacobian", "newton_step"),
        "limiter": ("StepLimiter",),
        "rkorr": ("apply_relative_correction",),
        "servo": ("FeatureServo", "ServoStep"),
        "supervisor": ("Decision", "State", "Supervisor"),
    },
)
