"""The flags and errors scan --through-rsi and calibrate share (fvs_rsi/commands/robot_args.py)."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from fvs_rsi.cli import main

QUIET = ["--log-level", "error"]
COMMANDS = [["scan", "--through-rsi"], ["calibrate"]]


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c[0])
def test_a_taken_rsi_port_is_exit_2_with_one_line(tmp_path: Path, capsys, command) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        cfg = tmp_path / "cell.toml"
        rsi = f'[rsi]\nhost = "127.0.0.1"\nport = {port}\n'
        cfg.write_text(rsi + '[vision]\nsource = "synthetic"\n')
        out = tmp_path / "out"
        args = [*QUIET, *command, "--robot-external", "--config", str(cfg), "--out", str(out)]
        assert main([*args, "--connect-timeout", "0.5"]) == 2
    # scan prints its plan and progress first; the error is one line, the last, and the reason
    # is the operating system's, not uvloop's "could not bind"
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        err[-1] == f"fvs-rsi {command[0]}: cannot serve on 127.0.0.1:{port}: Address already in use"
    )
    assert not any("Traceback" in line or "cannot serve" in line for line in err[:-1])


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c[0])
@pytest.mark.parametrize("wait", ["0", "-1", "nan", "inf"])
def test_a_wait_that_is_not_a_positive_finite_time_is_refused(
    tmp_path: Path, capsys, command, wait
) -> None:
    args = [*QUIET, *command, "--robot-external", "--out", str(tmp_path / "out")]
    assert main([*args, "--connect-timeout", wait]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"fvs-rsi {command[0]}: --connect-timeout must be > 0"]
