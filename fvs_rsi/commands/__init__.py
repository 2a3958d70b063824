"""The CLI's subcommands, one module each: ``add_arguments(parser)`` and ``run(args) -> int``.

These modules hold the command line and the printing only: they read the config, call the
composition in fvs_rsi/service/app.py (the service and its camera worker),
fvs_rsi/service/bundled.py (the bundled emulator as the robot) and fvs_rsi/scan/, and turn
what goes wrong into one line and exit 2.
"""

from fvs_rsi.errors import FvsRsiError


class CommandError(FvsRsiError):
    """A user error (bad file, bad flag value): the CLI prints the message and exits 2."""
