"""`fvs-rsi rsi-config`: the real CLI writes the three robot files, they read back, and bad
input ends in exit 2 with one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from fvs_rsi.cli import main
from fvs_rsi.protocol.ethernet_config import read_ethernet_config

CONFIG = """
[rsi]
host = "0.0.0.0"
port = 49153
sentype = "FvsSen"
correction_frame = "tool"

[rsi.poscorr]
lower_m = [-0.4, -0.3, -0.2]
upper_m = [0.35, 0.3, 0.2]
max_rot_deg = 30.0
"""


@pytest.fixture
def config_file(tmp_path: Path) -> Path:
    path = tmp_path / "fvs.toml"
    path.write_text(CONFIG)
    return path


def test_writes_the_files_that_match_the_config(
    tmp_path: Path, config_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "robot"
    argv = ["rsi-config", "--config", str(config_file), "--out", str(out)]
    assert main([*argv, "--sensor-ip", "172.31.1.10"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "RSI_EthernetConfig.xml", "fvs_rsi.rsix", "fvs_rsi.src", "fvs_rsi_robot_notes.txt",
    ]  # fmt: skip
    assert str(out / "fvs_rsi.src") in capsys.readouterr().out

    ethernet = read_ethernet_config(out / "RSI_EthernetConfig.xml")
    assert (ethernet.ip_number, ethernet.port, ethernet.sentype) == ("172.31.1.10", 49153, "FvsSen")
    assert not ethernet.onlysend
    assert ethernet.sent_elements == ("RIst", "RSol", "AIPos", "ASPos", "Delay")
    assert {tag: ethernet.holdon[tag] for tag in ("RKorr.X", "RKorr.C", "Stop")} == {
        "RKorr.X": 0, "RKorr.C": 0, "Stop": 0,
    }  # fmt: skip

    krl = (out / "fvs_rsi.src").read_bytes()
    assert b"RSI_ON(#RELATIVE, #IPO_FAST)\r\n" in krl

    notes = (out / "fvs_rsi_robot_notes.txt").read_text()
    assert "RefCorrSys = Tool" in notes
    assert "LowerLimX = -400 mm   UpperLimX = 350 mm" in notes
    assert "LowerLimZ = -200 mm   UpperLimZ = 200 mm" in notes
    assert "MaxRotAngle = 30 deg" in notes
    assert "Timeout = 100" in notes
    # POSCORRMON must sit above what POSCORR can reach (|(400, 300, 200)| = 538.5 mm).
    assert "MaxTrans = 593 mm" in notes

    # The check mode reads the file back and finds nothing wrong with it.
    check = ["rsi-config", "--config", str(config_file), "--check"]
    assert main([*check, str(out / "RSI_EthernetConfig.xml")]) == 0
    assert "reads: EStr, RKorr, Stop" in capsys.readouterr().out
    # ... and the directory as a pair: context + the Ethernet file its ConfigFile names.
    assert main([*check, str(out)]) == 0
    assert "POSCORR1 (PosCorr)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("version", "files", "create"),
    [
        (3, ["fvs_rsi.rsi", "fvs_rsi.rsi.diagram", "fvs_rsi.rsi.xml"], 'RSI_CREATE("fvs_rsi.rsi"'),
        (4, ["fvs_rsi.rsix"], 'RSI_CREATE("fvs_rsi"'),
    ],
)
def test_rsi_version_picks_the_context_files_and_the_create_call(
    tmp_path: Path, config_file: Path, version: int, files: list[str], create: str
) -> None:
    out = tmp_path / "robot"
    argv = [
        "rsi-config",
        "--config",
        str(config_file),
        "--out",
        str(out),
        "--sensor-ip",
        "10.0.0.2",
    ]
    assert main([*argv, "--rsi-version", str(version)]) == 0
    context = sorted(p.name for p in out.iterdir() if p.name.startswith("fvs_rsi.rsi"))
    assert context == files
    assert create in (out / "fvs_rsi.src").read_text()
    check = ["rsi-config", "--config", str(config_file), "--check"]
    assert main([*check, str(out)]) == 0
    # the pair is checked against the config: other POSCORR limits are a problem
    config_file.write_text(CONFIG.replace("max_rot_deg = 30.0", "max_rot_deg = 20.0"))
    assert main([*check, str(out)]) == 1


def test_host_is_used_when_it_is_a_real_address(tmp_path: Path, config_file: Path) -> None:
    config_file.write_text(CONFIG.replace('"0.0.0.0"', '"10.1.2.3"'))
    assert main(["rsi-config", "--config", str(config_file), "--out", str(tmp_path / "o")]) == 0
    assert read_ethernet_config(tmp_path / "o" / "RSI_EthernetConfig.xml").ip_number == "10.1.2.3"


def test_check_reports_a_user_file_that_cannot_work(
    tmp_path: Path, config_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    user = tmp_path / "RSI_EthernetConfig.xml"
    user.write_text(
        "<ROOT><CONFIG><IP_NUMBER>10.0.0.1</IP_NUMBER><PORT>49152</PORT><SENTYPE>ImFree</SENTYPE>"
        "<ONLYSEND>FALSE</ONLYSEND></CONFIG><SEND><ELEMENTS>"
        '<ELEMENT TAG="DEF_AIPos" TYPE="DOUBLE" INDX="INTERNAL"/></ELEMENTS></SEND>'
        '<RECEIVE><ELEMENTS><ELEMENT TAG="RKorr.X" TYPE="DOUBLE" INDX="1" HOLDON="1"/>'
        "</ELEMENTS></RECEIVE></ROOT>"
    )
    assert main(["rsi-config", "--config", str(config_file), "--check", str(user)]) == 1
    out = capsys.readouterr().out
    for phrase in [
        "PORT 49152 but the service listens on [rsi] port 49153",
        "SENTYPE ImFree but [rsi] sentype is FvsSen",
        "DEF_RIst is not sent",
        "RKorr.X HOLDON is not 0",
        "RKorr.Y is not read",
        "Stop is not read",
    ]:
        assert phrase in out


def run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "fvs_rsi", *args], cwd=cwd, capture_output=True, text=True,
        timeout=60,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--out", "d"], "give the sensor PC's address with --sensor-ip"),
        (["--out", "d", "--sensor-ip", "robot"], "--sensor-ip 'robot' is not an IP address"),
        (["--check", "missing.xml"], "missing.xml: file not found"),
    ],
)
def test_user_errors_exit_2_with_one_line(
    tmp_path: Path, config_file: Path, args: list[str], message: str
) -> None:
    result = run_cli("rsi-config", "--config", str(config_file), *args, cwd=tmp_path)
    assert result.returncode == 2
    assert message in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "d").exists()


def test_port_zero_is_refused(tmp_path: Path, config_file: Path) -> None:
    config_file.write_text(CONFIG.replace("port = 49153", "port = 0"))
    args = ["rsi-config", "--config", str(config_file), "--sensor-ip", "10.0.0.2"]
    assert main([*args, "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists()


def test_existing_files_are_not_overwritten_without_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["rsi-config", "--out", str(tmp_path / "d"), "--sensor-ip", "10.0.0.2"]
    assert main(args) == 0
    (tmp_path / "d" / "fvs_rsi.src").write_text("user's edits")
    capsys.readouterr()
    assert main(args) == 2
    assert "--force" in capsys.readouterr().err
    assert (tmp_path / "d" / "fvs_rsi.src").read_text() == "user's edits"
    assert main([*args, "--force"]) == 0
    assert "RSI_MOVECORR()" in (tmp_path / "d" / "fvs_rsi.src").read_text()


@pytest.mark.parametrize("special", ["/dev/zero", "fifo"])
def test_check_refuses_devices_and_fifos_at_once(
    tmp_path: Path, config_file: Path, special: str
) -> None:
    # Before: /dev/zero grew without bound (6 GB in 20 s) and a FIFO hung the command.
    target = special
    if special == "fifo":
        import os

        os.mkfifo(tmp_path / "pipe.xml")
        target = str(tmp_path / "pipe.xml")
    result = run_cli("rsi-config", "--config", str(config_file), "--check", target, cwd=tmp_path)
    assert result.returncode == 2
    assert "not a regular file" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_check_refuses_a_200_mb_file_unread(tmp_path: Path, config_file: Path) -> None:
    big = tmp_path / "big.xml"
    with big.open("wb") as fh:
        fh.truncate(200 * 2**20)
    result = run_cli("rsi-config", "--config", str(config_file), "--check", str(big), cwd=tmp_path)
    assert result.returncode == 2 and "209715200 bytes, more than" in result.stderr
