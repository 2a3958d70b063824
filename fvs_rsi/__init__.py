"""fvs-rsi: feature-based visual servoing of a KUKA robot to a hole, over RSI.

The public API (see docs/api.md)::

    from fvs_rsi import FeatureServo, FvsRsiError, ServiceCore, Settings, detect_hole

Names other than FvsRsiError load their module on first use: ``import fvs_rsi`` stays cheap.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from fvs_rsi._lazy import lazy_exports
from fvs_rsi.errors import FvsRsiError

__version__ = "0.1.0"

_names, __getattr__, _ = lazy_exports(  # __all__ is spelled out below, for linters
    __name__,
    {
        "config": ("Settings", "load_settings"),
        "control.servo": ("FeatureServo",),
        "service.core": ("ServiceCore",),
        "service.events": ("CycleEvent", "EventKind", "Reply"),
        "vision.detector": ("detect_hole",),
    },
)
__all__ = [
    "CycleEvent",
    "EventKind",
    "FeatureServo",
    "FvsRsiError",
    "Reply",
    "ServiceCore",
    "Settings",
    "__version__",
    "detect_hole",
    "load_settings",
]


def __dir__() -> list[str]:
    return sorted(__all__)


if TYPE_CHECKING:  # what the lazy names are, for type checkers
    from fvs_rsi.config import Settings, load_settings
    from fvs_rsi.control.servo import FeatureServo
    from fvs_rsi.service.core import ServiceCore
    from fvs_rsi.service.events import CycleEvent, EventKind, Reply
    from fvs_rsi.vision.detector import detect_hole
