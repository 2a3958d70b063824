"""Viewpoint scanning (the paper's section III.B): from which camera distances and angles is the
hole identified, and how reliably? See docs/scan.md."""

from fvs_rsi._lazy import lazy_exports

_EXPORTS = {
    "ViewpointResult": "fvs_rsi.scan.attempts",
    "judge_attempt": "fvs_rsi.scan.attempts",
    "summarise": "fvs_rsi.scan.attempts",
    "Grid": "fvs_rsi.scan.grid",
    "GridError": "fvs_rsi.scan.grid",
    "Viewpoint": "fvs_rsi.scan.grid",
    "build_grid": "fvs_rsi.scan.grid",
    "run_offline": "fvs_rsi.scan.offline",
    "Recommendation": "fvs_rsi.scan.recommend",
    "recommend": "fvs_rsi.scan.recommend",
    "RobotWatch": "fvs_rsi.scan.robot_watch",
    "serve_scan": "fvs_rsi.scan.serve",
    "ObservationTap": "fvs_rsi.scan.through_rsi",
    "RsiScanResult": "fvs_rsi.scan.through_rsi",
    "RsiScanner": "fvs_rsi.scan.through_rsi",
    "ScanAborted": "fvs_rsi.scan.through_rsi",
    "check_workspace": "fvs_rsi.scan.workspace",
    "envelope_check": "fvs_rsi.scan.workspace",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
