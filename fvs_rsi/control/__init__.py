"""The servo and what guards it, pure: features and the Jacobian, the step limiter, pose
fusion, the supervisor, and the camera step as the robot's RKorr. No clock, no I/O."""

from fvs_rsi._lazy import lazy_exports

_EXPORTS = {
    "camera_step_to_rkorr": "fvs_rsi.control.correction",
    "FeaturePoints": "fvs_rsi.control.features",
    "desired_transform": "fvs_rsi.control.features",
    "error_vector": "fvs_rsi.control.features",
    "FusedPose": "fvs_rsi.control.fusion",
    "Fusion": "fvs_rsi.control.fusion",
    "PoseHistory": "fvs_rsi.control.fusion",
    "jacobian": "fvs_rsi.control.jacobian",
    "newton_step": "fvs_rsi.control.jacobian",
    "StepLimiter": "fvs_rsi.control.limiter",
    "apply_relative_correction": "fvs_rsi.control.rkorr",
    "FeatureServo": "fvs_rsi.control.servo",
    "ServoStep": "fvs_rsi.control.servo",
    "Decision": "fvs_rsi.control.supervisor",
    "State": "fvs_rsi.control.supervisor",
    "Supervisor": "fvs_rsi.control.supervisor",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
