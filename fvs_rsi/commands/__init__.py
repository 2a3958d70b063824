"""The CLI's subcommands, one module each: ``add_arguments(parser)`` and ``run(args) -> int``.

These modules are the composition root: the only place that reads config and wires the pure
cores, the asyncio edge, the vision worker and (for demo/simulate/scan) the bundled sim.
"""


class CommandError(Exception):
    """A user error (bad file, bad flag value): the CLI prints the message and exits 2."""
