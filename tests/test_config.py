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
        ("[control]\nbeta_p = -0.1\n", "control.beta_p", "greater than or equal to 0.000001"),
        ('[rsi]\nhost = "robot.local"\n', "rsi.host", "does not appear to be an IPv4 or IPv6"),
        ('[rsi]\ncorrection_frame = "world"\n', "rsi.correction_frame", "'base' or 'tool'"),
        ("[rsi.poscorr]\nlower_m = [0.1, -0.5, -0.5]\n", "rsi.poscorr", "lower_m < 0 < upper_m"),
        ("[target]\nz = nan\n", "target.z", "finite number"),
        (
            "[rsi]\nkeep_warm_lead_us = 4001\n",
            "rsi.keep_warm_lead_us",
            "less than or equal to 4000",
        ),
        (
            "[rsi]\nkeep_warm_spin_cap_us = -5\n",
            "rsi.keep_warm_spin_cap_us",
            "greater than or equal to 1",
        ),
        # Before [rsi] keep_warm, 0 µs meant off: now it is refused and says what to write.
        (
            "[rsi]\nkeep_warm_lead_us = 0\n",
            "rsi.keep_warm_lead_us",
            'does not turn keep-warm off: set keep_warm = "off"',
        ),
        ('[rsi]\nkeep_warm = "yes"\n', "rsi.keep_warm", "'auto', 'on' or 'off'"),
        (
            "[rsi]\nkeep_warm_lead_us = 2000\nkeep_warm_spin_cap_us = 1000\n",
            "rsi",
            "must be at least keep_warm_lead_us",
        ),
        # Issue #12: TOML values are taken strictly (no bool or string for a number) ...
        ("[rsi]\nport = true\n", "rsi.port", "valid integer (got True); TOML values are not"),
        ('[control]\nv_max = "0.05"\n', "control.v_max", "valid number (got '0.05'"),
        ("[safety]\ndecel = true\n", "safety.decel", "valid number (got True"),
        ('[safety]\nstop_cycles = "10"\n', "safety.stop_cycles", "valid integer (got '10'"),
        ("[rsi]\nport = 49152.0\n", "rsi.port", "valid integer"),
        ("[vision]\naverage_frames = 0\n", "vision.average_frames", "greater than or equal to 1"),
        ("[vision]\naverage_frames = 101\n", "vision.average_frames", "less than or equal to 100"),
        ('[vision]\naverage_frames = "3"\n', "vision.average_frames", "valid integer (got '3'"),
        ("[insertion]\nlock_frames = 4\n", "insertion.lock_frames", "greater than or equal to 5"),
        (
            "[insertion]\nlock_frames = 1001\n",
            "insertion.lock_frames",
            "less than or equal to 1000",
        ),
        ('[insertion]\nlock_frames = "9"\n', "insertion.lock_frames", "valid integer (got '9'"),
        ("[vision]\nnoise = 1\n", "vision.noise", "unknown key"),
        ("[vision]\nworker_nice = 20\n", "vision.worker_nice", "less than or equal to 19"),
        ("[vision]\nworker_nice = -5\n", "vision.worker_nice", "greater than or equal to 0"),
        (
            '[vision]\nworker_policy = "fifo"\n',
            "vision.worker_policy",
            "'idle', 'batch' or 'other'",
        ),
        ('[vision]\nworker_session = "none"\n', "vision.worker_session", "'own' or 'service'"),
        ("[vision.synthetic]\nnoise = 1\n", "vision.synthetic.noise", "valid boolean"),
        # ... and plausible, with the unit in the message
        ("[target]\nz = 1e-300\n", "target.z", "0.1 m (the camera's depth range)"),
        ("[target]\nz = 5.0\n", "target.z", "less than or equal to 3 m"),
        ("[camera.mount]\nx = 10.0\n", "camera.mount.x", "less than or equal to 1 m (got 10.0)"),
        ("[camera.mount]\nx = 1e300\n", "camera.mount.x", "less than or equal to 1 m"),
        ("[vision]\nmax_jump_m = 1e300\n", "vision.max_jump_m", "less than or equal to 0.5 m"),
        ("[vision]\nmax_jump_deg = 1e-300\n", "vision.max_jump_deg", "0.01 deg"),
        ("[vision]\nmax_age_s = 1e-300\n", "vision.max_age_s", "0.001 s"),
        ("[rsi.poscorr]\nupper_m = [100.0, 0.5, 0.5]\n", "rsi.poscorr.upper_m.0", "2 m"),
        ("[rsi.poscorr]\nlower_m = [-0.5, -100.0, -0.5]\n", "rsi.poscorr.lower_m.1", "-2 m"),
        ("[control]\na_max = 1e300\n", "control.a_max", "50 m/s²"),
        ("[safety]\ndecel = 1e-300\n", "safety.decel", "0.001 m/s²"),
        ("[vision.synthetic.hole]\nx = 1e300\n", "vision.synthetic.hole.x", "10 m"),
        ("[scan]\nd_m = [0.3, 1e300, 0.3]\n", "scan.d_m.1", "360 m or deg"),
        ("[rsi]\ntool_number = 0\n", "rsi.tool_number", "greater than or equal to 1"),
        ("[rsi]\nbase_number = 33\n", "rsi.base_number", "less than or equal to 32"),
        # the keys of issues 11, 13, 15 and 17: refused with their unit too
        ("[vision]\nexpected_radius_m = 0.0\n", "vision.expected_radius_m", "than 0.002 m"),
        ("[vision]\nradius_tolerance = 1.5\n", "vision.radius_tolerance", "0.99 (relative)"),
        ("[vision.synthetic]\nrim_dropout_max = 2.0\n", "vision.synthetic.rim_dropout_max", "1 (a"),
        (
            "[vision.synthetic]\npatch_edge_outlier_share = 1.5\n",
            "vision.synthetic.patch_edge_outlier_share",
            "less than or equal to 1 (a share)",
        ),
        (
            "[vision.synthetic]\nflying_beyond_m = 1e300\n",
            "vision.synthetic.flying_beyond_m",
            "0.2 m",
        ),
        (
            "[vision.synthetic]\nflying_pixel_share = [0.5, 0.1]\n",
            "vision.synthetic",
            "low <= high",
        ),
        (
            "[vision.synthetic]\nsubpixel_rms_px = 2.0\n",
            "vision.synthetic.subpixel_rms_px",
            "1 px",
        ),
        (
            '[vision.synthetic]\nstereo_occlusion = "off"\n',
            "vision.synthetic.stereo_occlusion",
            "valid boolean",
        ),
        (
            "[vision.synthetic]\nmixed_across_shadow = 1\n",
            "vision.synthetic.mixed_across_shadow",
            "valid boolean",
        ),
        (
            "[vision.synthetic]\nback_wall_tilt_deg = 90.0\n",
            "vision.synthetic.back_wall_tilt_deg",
            "60 deg",
        ),
        (
            "[vision.synthetic.mount]\nz = 5.0\n",
            "vision.synthetic.mount.z",
            "equal to 1 m (got 5.0)",
        ),
        ("[safety]\nreach_m = 1e300\n", "safety.reach_m", "less than or equal to 20 m"),
        ("[safety]\nrobot_speed = 0.0\n", "safety.robot_speed", "greater than 0 m/s"),
        ("[safety]\nrobot_turn_rate = 1e9\n", "safety.robot_turn_rate", "3600 deg/s"),
        ("[safety]\nsettle_s = nan\n", "safety.settle_s", "finite number"),
        ("[telemetry]\nlive_port = 70000\n", "telemetry.live_port", "less than or equal to 65535"),
        ("[telemetry]\npose_rate_hz = 1e6\n", "telemetry.pose_rate_hz", "250 Hz"),
        ("[telemetry]\nimage_rate_hz = 0.0\n", "telemetry.image_rate_hz", "greater than 0 Hz"),
        ('[telemetry]\nlive_host = "localhost"\n', "telemetry.live_host", "IPv4 or IPv6"),
        ('[rsi]\nallowed_robots = ["10.0.0.2:99999"]\n', "rsi.allowed_robots", "port 1-65535"),
        ('[rsi]\nallowed_robots = ["*", "10.0.0.2"]\n', "rsi.allowed_robots", "the only entry"),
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
    assert config_error(tmp_path) == (
        f"config error: {tmp_path}: a directory, not a regular file: refused"
    )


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


def test_environment_strings_still_convert(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # The environment has only strings: there "0.05" is the number, as it always was.
    monkeypatch.setenv("FVS_CONTROL__V_MAX", "0.07")
    monkeypatch.setenv("FVS_SAFETY__STOP_CYCLES", "12")
    path = write(tmp_path, "[rsi]\nport = 49153\n")
    settings = load_settings(path)
    assert settings.control.v_max == 0.07 and settings.safety.stop_cycles == 12
    assert settings.rsi.port == 49153


def test_integers_where_floats_belong_are_fine(tmp_path: Path) -> None:
    settings = load_settings(write(tmp_path, "[control]\nv_max = 1\n[target]\nz = 1\n"))
    assert settings.control.v_max == 1.0 and settings.target.z == 1.0
