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
    "pa_osc.cli.campaign",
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
    from pa_osc import __version__

    parser = ArgumentParser(
        prog="pa-osc",
        description="Operational-space control of planar PA^(N-1) underactuated arms.",
    )
    parser.add_argument("--version", action="version", version=f"pa-osc {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in SUBCOMMANDS:
        if importlib.util.find_spec(name) is None:
            continue
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``pa-osc`` with ``argv`` (default: the process arguments); return the exit code."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    known = parser._option_string_actions  # the top-level options: -h, --help, --version
    if argv and argv[0].startswith("-") and argv[0].split("=")[0] not in known:
        print(
            f"pa-osc: error: unknown option {argv[0]!r} before the COMMAND; options go after "
            "it (pa-osc COMMAND --option); see `pa-osc --help`",
            file=sys.stderr,
        )
        return 2
    try:
        args, extra = parser.parse_known_args(argv)
    except SystemExit as stop:  # --help, or an argument mistake already printed
        return stop.code if isinstance(stop.code, int) else 2
    if extra:  # name the subcommand whose usage to read, not the top level
        prog = f"pa-osc {args.command}"
        print(
            f"{prog}: error: unrecognized arguments: {' '.join(extra)}; see `{prog} --help`",
            file=sys.stderr,
        )
        return 2
    try:
        return int(args.func(args) or 0)
    except PaOscError as exc:
        print(f"pa-osc {args.command}: error: {_short(str(exc))}", file=sys.stderr)
        return 2
    except (FileExistsError, NotADirectoryError) as exc:  # a file where a folder is needed
        print(
            f"pa-osc {args.command}: error: cannot use {exc.filename!r}: a file is in the "
            "way where a folder is needed; choose another path or move the file",
            file=sys.stderr,
        )
        return 2
    except OSError as exc:  # an output path that cannot be written, a missing input file
        where = f" {exc.filename!r}" if exc.filename else ""
        print(
            f"pa-osc {args.command}: error: cannot use{where}: {exc.strerror or exc}; "
            "check that the path exists and is writable",
            file=sys.stderr,
        )
        return 2


MESSAGE_CHARS = 1000
"""The longest error message printed: a message quoting a user's value stays short."""


def _short(message: str) -> str:
    """``message`` cut to :data:`MESSAGE_CHARS` characters."""
    return message if len(message) <= MESSAGE_CHARS else f"{message[: MESSAGE_CHARS - 1]}…"


if __name__ == "__main__":
    sys.exit(main())
