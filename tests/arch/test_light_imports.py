"""The production service loads no simulator: sim is imported only when a synthetic source is
chosen (fvs_rsi/service/app.py), and the CLI imports only the command it runs."""

from __future__ import annotations

import subprocess
import sys


def _run(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def test_the_serve_command_imports_no_simulator() -> None:
    done = _run("import fvs_rsi.commands.serve, sys; assert 'sim' not in sys.modules")
    assert done.returncode == 0, done.stderr


def test_the_cli_running_serve_imports_neither_sim_nor_matplotlib() -> None:
    code = (
        "import sys; from fvs_rsi import cli; cli.build_parser('serve').parse_args(['serve']); "
        "bad = [m for m in ('sim', 'matplotlib') if m in sys.modules]; assert not bad, bad"
    )
    done = _run(code)
    assert done.returncode == 0, done.stderr


def test_choosing_the_synthetic_camera_does_import_the_simulator() -> None:
    code = (
        "import sys; from fvs_rsi.config import Settings; from fvs_rsi.service.app import "
        "make_vision; s = Settings(); "
        "s = s.model_copy(update={'vision': s.vision.model_copy(update={'source': 'synthetic'})});"
        " make_vision(s); assert 'sim' in sys.modules"
    )
    done = _run(code)
    assert done.returncode == 0, done.stderr
