"""Shared test set-up.

- Async tests run on uvloop, the event loop the service and the emulator use in production.
- Hypothesis draws the same examples every run (derandomize), with or without CI=true: a red
  run must come from the change, not from a new random draw, and a newcomer's
  `python3 -m pytest -q` is CI's. To explore afresh, `HYPOTHESIS_PROFILE=explore` (random draws,
  as before); what it finds goes into a test (tests/vision/test_detector.py keeps two such
  draws as strict xfails).
"""

import os
from collections.abc import Callable, Mapping

import pytest
import uvloop
from hypothesis import settings

settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def pytest_asyncio_loop_factories(
    config: pytest.Config, item: pytest.Item
) -> Mapping[str, Callable[[], object]]:
    return {"uvloop": uvloop.new_event_loop}
