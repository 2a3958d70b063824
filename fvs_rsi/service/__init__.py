"""The running service: the sans-I/O core (core.py, its events), the asyncio edge (udp.py),
the runner with its camera worker and telemetry, and their assembly (app.py, bundled.py)."""

from fvs_rsi._lazy import lazy_exports

_EXPORTS = {
    "SetupError": "fvs_rsi.service.app",
    "make_service": "fvs_rsi.service.app",
    "make_vision": "fvs_rsi.service.app",
    "serve_in_background": "fvs_rsi.service.app",
    "CoreCounters": "fvs_rsi.service.core",
    "ServiceCore": "fvs_rsi.service.core",
    "CycleEvent": "fvs_rsi.service.events",
    "CycleRecord": "fvs_rsi.service.events",
    "EventKind": "fvs_rsi.service.events",
    "RecordSink": "fvs_rsi.service.events",
    "Reply": "fvs_rsi.service.events",
    "Service": "fvs_rsi.service.runner",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
