"""docs/api.md: the top-level API exists as documented and the usage example runs."""

from __future__ import annotations

import re
from pathlib import Path

import fvs_rsi

DOC = Path(__file__).resolve().parents[2] / "docs" / "api.md"


def test_the_documented_names_are_the_top_level_api() -> None:
    from fvs_rsi import FeatureServo, FvsRsiError, ServiceCore, Settings, detect_hole

    assert all(callable(x) for x in (FeatureServo, ServiceCore, Settings, detect_hole))
    assert issubclass(FvsRsiError, Exception) and "ServiceCore" in fvs_rsi.__all__


def test_every_listed_name_of_every_package_is_there() -> None:
    import importlib

    for package in ("fvs_rsi", *(f"fvs_rsi.{p}" for p in ("analysis", "control", "protocol"))):
        module = importlib.import_module(package)
        assert all(getattr(module, name) is not None for name in module.__all__), package
    for package in ("scan", "service", "vision"):
        module = importlib.import_module(f"fvs_rsi.{package}")
        assert module.__all__ == sorted(dir(module)) and module.__all__
        assert all(getattr(module, name) is not None for name in module.__all__), package


def test_the_usage_example_runs(capsys) -> None:
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) == 2
    exec(compile(blocks[1], str(DOC), "exec"), {})
    out = capsys.readouterr().out
    assert "|e| = " in out and "refused:" in out
