"""``fvs-rsi``: one entry point, one subcommand per job (see fvs_rsi/commands/)."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from fvs_rsi import __version__
from fvs_rsi.errors import FvsRsiError
from fvs_rsi.logs import configure_logging

# name -> module under fvs_rsi.commands
COMMANDS: dict[str, str] = {
    "rsi-config": "rsi_config",
    "serve": "serve",
    "demo": "demo",
    "simulate": "simulate",
    "scan": "scan",
    "detect": "detect",
    "calibrate": "calibrate",
    "doctor": "doctor",
    "plot": "plot",
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The whole command line; with ``only`` (a command's name) just that command's module is
    imported and the others are listed bare, so ``fvs-rsi serve`` loads neither the simulator
    nor the plotting that other commands need."""
    parser = argparse.ArgumentParser(
        prog="fvs-rsi",
        description="Feature-based visual servoing of a KUKA robot to a hole over RSI.",
    )
    parser.add_argument("--version", action="version", version=f"fvs-rsi {__version__}")
    parser.add_argument(
        "--log-format", choices=("json", "console"), default="json", help="log line format"
    )
    parser.add_argument(
        "--log-level", default="info", choices=("debug", "info", "warning", "error")
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module_name in COMMANDS.items():
        if only is not None and name != only:
            sub.add_parser(name)
            continue
        module = importlib.import_module(f"fvs_rsi.commands.{module_name}")
        doc = (module.__doc__ or "").strip().splitlines()
        p = sub.add_parser(name, help=doc[0] if doc else None, description=module.__doc__)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    chosen = next((a for a in argv if a in COMMANDS), None)  # no option takes one as its value
    parser = build_parser(chosen)
    args = parser.parse_args(argv)
    configure_logging(args.log_format, args.log_level)
    try:
        return int(args._run(args))
    except FvsRsiError as exc:  # a config, command-line or file problem, phrased as one line
        print(f"fvs-rsi {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
