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

_EXPORTS = {
    "CycleEvent": "fvs_rsi.service.events",
    "EventKind": "fvs_rsi.service.events",
    "FeatureServo": "fvs_rsi.control.servo",
    "Reply": "fvs_rsi.service.events",
    "ServiceCore": "fvs_rsi.service.core",
    "Settings": "fvs_rsi.config",
    "detect_hole": "fvs_rsi.vision.detector",
    "load_settings": "fvs_rsi.config",
}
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
__getattr__, _dir = lazy_exports(__name__, _EXPORTS)


def __dir__() -> list[str]:
    return sorted(__all__)


if TYPE_CHECKING:  # what the lazy names are, for type checkers
    from fvs_rsi.config import Settings, load_settings
    from fvs_rsi.control.servo import FeatureServo
    from fvs_rsi.service.core import ServiceCore
    from fvs_rsi.service.events import CycleEvent, EventKind, Reply
    from fvs_rsi.vision.detector import detect_hole
