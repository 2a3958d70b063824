"""``fvs-rsi simulate``: the paper's experiment offline, against our own expected figures."""

import json
from pathlib import Path

import pytest
from PIL import Image

from fvs_rsi.analysis.trajectory_io import read_trajectory_csv
from fvs_rsi.cli import main


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory) -> tuple[int, Path]:
    out = tmp_path_factory.mktemp("simulate") / "out"
    return main(["simulate", "--out", str(out)]), out


def test_writes_the_files(paper_run) -> None:
    rc, out = paper_run
    assert rc == 0
    for name in ("errors.png", "translations.png", "rotations.png", "convergence.png"):
        with Image.open(out / name) as img:
            assert img.format == "PNG"
    traj = read_trajectory_csv(out / "trajectory.csv")
    assert len(traj.t_s) == 10001 and traj.t_s[-1] == pytest.approx(40.0)


def test_summary_matches_the_expected_figures(paper_run) -> None:
    # paper-notes.md: ~15 s to 10 mm / 1°, ~24 s to 1 mm / 0.1°; 0.2 mm and <= 0.16° a cycle.
    _, out = paper_run
    s = json.loads((out / "summary.json").read_text())
    assert s["converged"] is True
    assert 14.0 <= s["time_to_10mm_1deg_s"] <= 16.0
    assert 23.0 <= s["time_to_1mm_0p1deg_s"] <= 25.0
    assert s["final_position_error_mm"] < 0.05 and s["final_axis_error_deg"] < 0.005
    assert s["max_step_mm"] == pytest.approx(0.2, rel=1e-9)
    assert s["max_step_deg"] <= 0.16


def test_translation_runs_at_the_v_max_cap_at_first(paper_run) -> None:
    _, out = paper_run
    traj = read_trajectory_csv(out / "trajectory.csv")
    first_2s = traj.step_mm[traj.t_s < 2.0]
    assert first_2s == pytest.approx(0.2, rel=1e-8)
    assert traj.step_mm[-1] < 1e-3  # the exponential tail


def test_short_run_does_not_converge(tmp_path, capsys) -> None:
    assert main(["simulate", "--duration", "5", "--no-plots", "--out", str(tmp_path)]) == 1
    s = json.loads(capsys.readouterr().out)
    assert s["converged"] is False
    assert s["time_to_10mm_1deg_s"] is None and s["time_to_1mm_0p1deg_s"] is None
    assert not (tmp_path / "errors.png").exists()


@pytest.mark.parametrize(
    ("line", "key"),
    [
        ("cycle_s = 0.0", "control.cycle_s"),
        ("v_max = -0.05", "control.v_max"),
        ("w_max = 0", "control.w_max"),
        ("beta_p = -0.001", "control.beta_p"),
        ("beta_r = 2.0", "control.beta_r"),
        ('limiter = "fast"', "control.limiter"),
        ("axis_length = 0.0", "control.axis_length"),
        ("a_max = -1.0", "control.a_max"),
        ("alpha_max = nan", "control.alpha_max"),
        ("gain = 1.0", "control.gain"),
    ],
)
def test_out_of_range_control_values_are_config_errors(
    tmp_path, capsys, line: str, key: str
) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f"[control]\n{line}\n")
    assert main(["simulate", "--config", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert key in err and err.count("\n") == 1


@pytest.mark.parametrize("duration", ["0", "-3", "nan", "1e9"])
def test_bad_duration_is_a_user_error(tmp_path, capsys, duration: str) -> None:
    assert main(["simulate", "--duration", duration, "--out", str(tmp_path)]) == 2
    assert "--duration" in capsys.readouterr().err


def test_unwritable_out_is_a_user_error(tmp_path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["simulate", "--duration", "0.1", "--out", str(blocker / "sub")]) == 2
    assert "cannot create" in capsys.readouterr().err
