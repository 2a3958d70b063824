"""The ``figures`` fixture: what a scenario measured, for docs/reliability.md.

A test fills the dict (scenario name, cycles, late, rejected, max step, recovery time, ...).
When FVS_RELIABILITY_FIGURES names a file, each test's figures are appended to it as one JSON
line with the test's outcome, passed or not (``benchmarks/reliability_report.py`` reads them
back into the table); otherwise nothing is written.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from typing import Any

import pytest

FIGURES_ENV = "FVS_RELIABILITY_FIGURES"


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]):
    report = yield
    if report.when == "call":
        item.stash[_OUTCOME] = report.outcome
    return report


_OUTCOME = pytest.StashKey[str]()


@pytest.fixture
def figures(request: pytest.FixtureRequest) -> Iterator[dict[str, Any]]:
    found: dict[str, Any] = {}
    yield found
    path = os.environ.get(FIGURES_ENV)
    if path and found:
        outcome = request.node.stash.get(_OUTCOME, "error")
        line = {"test": request.node.nodeid, "outcome": outcome, **found}
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(line, default=float) + "\n")
