"""The ``pa-osc`` command: one entry point, one module per subcommand.

Each module in :data:`SUBCOMMANDS` defines ``register(subparsers)``, which adds its
parser and sets ``func`` to a handler taking the parsed namespace and returning an
exit code. Modules keep heavy imports inside their handlers so ``pa-osc --help``
stays fast. Library errors and argument mistakes are printed as one line (the cause
and the fix) and exit with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from collections.abc import Sequence
from typing import NoReturn

from pa_osc.errors import PaOscError

__all__ = ["SUBCOMMANDS", "ArgumentParser", "build_parser", "main"]

SUBCOMMANDS = (
    "pa_osc.cli.urdf",
    "pa_osc.cli.simulate",
    "pa_osc.cli.view",
    "pa_osc.cli.rig",
    "pa_osc.cli.sweep",
    "pa_osc.cli.paper",
    "pa_osc.cli.bench",
)


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors: the mistake, then where the usage is.

    Subparsers inherit the class, so every subcommand reports the same way.
    """

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE; see `PROG --help``` and exit with status 2."""
        self.exit(2, f"{self.prog}: error: {message}; see `{self.prog} --help`\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available subcommand registered."""
    parser = ArgumentParser(
        prog="pa-osc",
        description="Operational-space control of planar PA^(N-1) underactuated arms.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in SUBCOMMANDS:
        if importlib.util.find_spec(name) is None:
            continue
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``pa-osc`` with ``argv`` (default: the process arguments); return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, or an argument mistake already printed
        return stop.code if isinstance(stop.code, int) else 2
    try:
        return int(args.func(args) or 0)
    except PaOscError as exc:
        print(f"pa-osc {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # an output path that cannot be written, a missing input file
        where = f" {exc.filename!r}" if exc.filename else ""
        print(
            f"pa-osc {args.command}: error: cannot use{where}: {exc.strerror or exc}; "
            "check that the path exists and is writable",
            file=sys.stderr,
        )
        return 2


if __name__ == "__main__":
    sys.exit(main())
