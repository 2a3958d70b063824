"""Viewpoint scanning (the paper's section III.B): from which camera distances and angles is the
hole identified, and how reliably? See docs/scan.md."""

from fvs_rsi._lazy import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "attempts": ("ViewpointResult", "judge_attempt", "summarise"),
        "grid": ("Grid", "GridError", "Viewpoint", "build_grid"),
        "offline": ("run_offline",),
        "recommend": ("Recommendation", "recommend"),
        "robot_watch": ("RobotWatch",),
        "serve": ("serve_scan",),
        "through_rsi": ("ObservationTap", "RsiScanResult", "RsiScanner", "ScanAborted"),
        "workspace": ("check_workspace", "envelope_check"),
    },
)
