"""Every exception class the project defines derives from FvsRsiError."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import fvs_rsi
import sim
from fvs_rsi import FvsRsiError


def _modules() -> list[str]:
    names = []
    for pkg in (fvs_rsi, sim):
        for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            if not info.name.endswith("__main__"):  # running it would parse sys.argv
                names.append(info.name)
    return names


def test_all_project_exceptions_share_one_base() -> None:
    found = {}
    for name in _modules():
        module = importlib.import_module(name)
        for cls_name, cls in inspect.getmembers(module, inspect.isclass):
            if issubclass(cls, BaseException) and cls.__module__ == name:
                found[f"{name}.{cls_name}"] = cls
    assert len(found) >= 12  # config, protocol, ethernet config, hole frame, grid, scan, ...
    strays = [name for name, cls in found.items() if not issubclass(cls, FvsRsiError)]
    assert strays == []
