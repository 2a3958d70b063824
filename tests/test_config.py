"""fvs_rsi.config: every bad config is one ConfigError line naming the file, the key and the
problem; env overrides; the example file documents every key with its default."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import typing
from pathlib import Path

import pytest
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from fvs_rsi.config import ConfigError, Settings, load_settings

EXAMPLE = Path(__file__).resolve().parents[1] / "config" / "example.toml"


@pytest.fixture(autouse=True)
def _clean_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in list(os.environ):
        if name.upper().startswith("FVS_"):
            monkeypatch.delenv(name)


def write(tmp_path: Path, text: str | bytes, name: str = "fvs.toml") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


def config_error(path: Path | str | None) -> str:
    with pytest.raises(ConfigError) as info:
        load_settings(path)
    message = str(info.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize(
    ("toml", "key", "problem"),
    [
        ("colour = 1\n", "colour", "unknown key"),
        ("[rsi]\nprot = 49152\n", "rsi.prot", "unknown key"),
        ("[rsi.poscorr]\nmax_rot = 3\n", "rsi.poscorr.max_rot", "unknown key"),
        ("[vision.synthetic.hole]\nq = 3\n", "vision.synthetic.hole.q", "unknown key"),
        ('[rsi]\nport = "high"\n', "rsi.port", "valid integer"),
        ("[rsi]\nport = 70000\n", "rsi.port", "less than or equal to 65535"),
        ("[control]\nbeta_p = -0.1\n", "control.beta_p", "greater than 0"),
        ('[rsi]\nhost = "robot.local"\n', "rsi.host", "does not appear to be an IPv4 or IPv6"),
        ('[rsi]\ncorrection_frame = "world"\n', "rsi.correction_frame", "'base' or 'tool'"),
        ("[rsi.poscorr]\nlower_m = [0.1, -0.5, -0.5]\n", "rsi.poscorr", "lower_m < 0 < upper_m"),
        ("[target]\nz = nan\n", "target.z", "finite number"),
    ],
)
def test_bad_value_names_file_key_and_problem(
    tmp_path: Path, toml: str, key: str, problem: str
) -> None:
    path = write(tmp_path, toml)
    message = config_error(path)
    assert message.startswith(f"config error: {path}: {key}: ")
    assert problem in message


def test_wrong_type_shows_the_value_given(tmp_path: Path) -> None:
    assert "(got 'high')" in config_error(write(tmp_path, '[rsi]\nport = "high"\n'))


def test_several_problems_report_the_first_and_a_count(tmp_path: Path) -> None:
    message = config_error(write(tmp_path, "[rsi]\nport = 70000\nprot = 1\n"))
    assert message.endswith("(and 1 more)")


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        ("[rsi\nport = 1\n", "not valid TOML: Expected ']'"),
        ("[rsi]\nport = \n", "not valid TOML"),
        (b"\xff\xfe[rsi]\n", "not valid TOML: not UTF-8 text (byte 0)"),
    ],
)
def test_unreadable_toml(tmp_path: Path, content: str | bytes, problem: str) -> None:
    path = write(tmp_path, content)
    message = config_error(path)
    assert message.startswith(f"config error: {path}: ")
    assert problem in message


def test_missing_file_and_directory(tmp_path: Path) -> None:
    assert config_error(tmp_path / "nope.toml") == f"config file {tmp_path}/nope.toml not found"
    assert config_error(tmp_path) == f"config error: {tmp_path}: not a regular file"


def test_env_overrides_file_and_merges_with_its_table(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write(tmp_path, '[rsi]\nhost = "10.0.0.7"\nport = 49153\n')
    monkeypatch.setenv("FVS_RSI__PORT", "49160")
    monkeypatch.setenv("FVS_RSI__POSCORR__MAX_ROT_DEG", "30")
    settings = load_settings(path)
    assert settings.rsi.port == 49160
    assert settings.rsi.host == "10.0.0.7"  # the rest of the file's [rsi] table stays
    assert settings.rsi.poscorr.max_rot_deg == 30.0
    assert load_settings().rsi.port == 49160  # no file: defaults + environment


def test_bad_env_value_names_the_variable(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write(tmp_path, "[rsi]\nport = 49153\n")
    monkeypatch.setenv("FVS_RSI__PORT", "high")
    message = config_error(path)
    assert message.startswith(f"config error: {path}: rsi.port (from FVS_RSI__PORT): ")


def test_unknown_nested_env_key_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FVS_RSI__PROT", "1")
    assert "rsi.prot (from FVS_RSI__PROT): unknown key" in config_error(None)


def test_fvs_config_names_the_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write(tmp_path, "[rsi]\nport = 49999\n")
    monkeypatch.setenv("FVS_CONFIG", str(path))
    assert load_settings().rsi.port == 49999
    path.write_text("[rsi]\nprot = 1\n")
    assert config_error(None).startswith(f"config error: {path}: rsi.prot")


def test_no_file_gives_the_defaults() -> None:
    assert load_settings() == Settings()


def _leaf_keys(model: type[BaseModel], prefix: str = "") -> list[tuple[str, str]]:
    """(table, key) of every setting; tables are the dotted paths of nested models."""
    keys = []
    for name, field in model.model_fields.items():
        annotation = field.annotation
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            keys += _leaf_keys(annotation, f"{prefix}.{name}" if prefix else name)
        else:
            keys.append((prefix, name))
    return keys


def _field(table: str, key: str) -> FieldInfo:
    model: type[BaseModel] = Settings
    for part in table.split("."):
        model = model.model_fields[part].annotation  # type: ignore[assignment]
    return model.model_fields[key]


def test_example_file_loads_to_the_defaults_and_documents_every_key() -> None:
    assert load_settings(EXAMPLE) == Settings()
    text = EXAMPLE.read_text()
    tables = re.split(r"^\[([\w.]+)\]", text, flags=re.M)
    body = {tables[i]: tables[i + 1] for i in range(1, len(tables), 2)}
    for table, key in _leaf_keys(Settings):
        field = _field(table, key)
        if typing.get_origin(field.annotation) is dict:  # a free-form table of its own
            assert f"[{table}.{key}]" in text, f"[{table}.{key}] missing from {EXAMPLE.name}"
            continue
        assert table in body, f"[{table}] missing from {EXAMPLE.name}"
        # Optional keys are documented commented out ("# a_max = 0.5  # unit").
        assert re.search(rf"^#?\s*{key}\s*=", body[table], re.M), f"{table}.{key} undocumented"


def run_cli(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "fvs_rsi", *args], cwd=tmp_path, capture_output=True, text=True,
        timeout=60,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("[rsi]\nprot = 49152\n", "config error: bad.toml: rsi.prot: unknown key"),
        ("[rsi\n", "config error: bad.toml: not valid TOML"),
        ("[rsi]\nport = -1\n", "config error: bad.toml: rsi.port: Input should be greater"),
    ],
)
def test_cli_exits_2_with_one_line_and_no_traceback(
    tmp_path: Path, content: str, expected: str
) -> None:
    write(tmp_path, content, "bad.toml")
    result = run_cli(tmp_path, "rsi-config", "--config", "bad.toml", "--out", "d")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr
    assert lines[0].startswith(f"fvs-rsi rsi-config: {expected}")
    assert not (tmp_path / "d").exists()
    assert result.stdout == ""
