"""Draw the paper-style plots of a recorded run (``--record FILE.mcap``, ``fvs-rsi demo``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from fvs_rsi.analysis.mcap_read import read_recording, trajectory_from_recording
from fvs_rsi.analysis.plots import plot_run
from fvs_rsi.commands import CommandError
from fvs_rsi.config import load_settings
from fvs_rsi.control.features import desired_transform


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("recording", type=Path, help="the run's MCAP file")
    parser.add_argument("--out", type=Path, default=Path("plots"), help="folder for the PNGs")
    parser.add_argument(
        "--config", type=Path, help="TOML config: its [target] is the goal drawn (default: ours)"
    )


def plot_recording(recording: Path, out: Path, t_des_config: Path | None, title: str) -> list[Path]:
    """The four PNGs of ``recording`` in ``out``; CommandError (one line) if it cannot be."""
    t_des = desired_transform(load_settings(t_des_config).target)
    try:
        trajectory = trajectory_from_recording(read_recording(recording, ("/tf", "/servo")), t_des)
    except ValueError as exc:
        msg = str(exc)
        raise CommandError(
            msg if msg.startswith(str(recording)) else f"{recording}: {msg}"
        ) from None
    try:
        out.mkdir(parents=True, exist_ok=True)
        return plot_run(out, trajectory, t_des, title)
    except OSError as exc:
        raise CommandError(f"cannot write to {out}: {exc.strerror}") from None


def run(args: argparse.Namespace) -> int:
    for path in plot_recording(args.recording, args.out, args.config, args.recording.stem):
        print(path)
    return 0
