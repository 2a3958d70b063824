"""Shared test set-up.

- Async tests run on uvloop, the event loop the service and the emulator use in production.
- Under CI (CI=true) hypothesis draws the same examples every run (derandomize): a red CI must
  come from the change, not from a new random draw; locally it explores afresh each run.
"""

import os
from collections.abc import Callable, Mapping

import pytest
import uvloop
from hypothesis import settings

settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


def pytest_asyncio_loop_factories(
    config: pytest.Config, item: pytest.Item
) -> Mapping[str, Callable[[], object]]:
    return {"uvloop": uvloop.new_event_loop}
