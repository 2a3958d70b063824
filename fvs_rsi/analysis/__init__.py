"""Judging runs offline: the ideal closed loop, trajectories and their CSV, convergence
metrics and the paper-style plots. Nothing here runs on the packet path."""

from fvs_rsi._lazy import lazy_exports

_EXPORTS = {
    "ServoRefused": "fvs_rsi.analysis.ideal_loop",
    "run_ideal_loop": "fvs_rsi.analysis.ideal_loop",
    "plot_run": "fvs_rsi.analysis.plots",
    "convergence_summary": "fvs_rsi.analysis.run_metrics",
    "pose_errors": "fvs_rsi.analysis.run_metrics",
    "settling_time_s": "fvs_rsi.analysis.run_metrics",
    "Trajectory": "fvs_rsi.analysis.trajectory_io",
    "camera_steps": "fvs_rsi.analysis.trajectory_io",
    "read_trajectory_csv": "fvs_rsi.analysis.trajectory_io",
    "write_trajectory_csv": "fvs_rsi.analysis.trajectory_io",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
