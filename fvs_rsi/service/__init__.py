"""The running service: the sans-I/O core (core.py, its events), the asyncio edge (udp.py),
the runner with its camera worker and telemetry, and their assembly (app.py, bundled.py)."""

from fvs_rsi._lazy import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "app": ("SetupError", "make_service", "make_vision", "serve_in_background"),
        "core": ("CoreCounters", "ServiceCore"),
        "events": ("CycleEvent", "CycleRecord", "EventKind", "RecordSink", "Reply"),
        "runner": ("Service",),
    },
)
