"""Judging runs offline: the ideal closed loop, trajectories and their CSV, convergence
metrics and the paper-style plots. Nothing here runs on the packet path."""

from fvs_rsi._lazy import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "ideal_loop": ("ServoRefused", "run_ideal_loop"),
        "mount_error": ("believed_hole_error",),
        "plots": ("plot_run",),
        "run_metrics": ("convergence_summary", "pose_errors", "settling_time_s"),
        "trajectory_io": (
            "Trajectory",
            "camera_steps",
            "read_trajectory_csv",
            "write_trajectory_csv",
        ),
    },
)
