"""The ``pa-osc`` command: one entry point, one module per subcommand.

Each module in :data:`SUBCOMMANDS` defines ``register(subparsers)``, which adds its
parser and sets ``func`` to a handler taking the parsed namespace and returning an
exit code. Modules keep heavy imports inside their handlers so ``pa-osc --help``
stays fast. Library errors and argument mistakes are printed as one line (the cause
and the fix) and exit with status 2. A result that could only be written to the temporary
directory (a full disk) is named with both paths and the command exits with status 1.
Every command runs under one signal policy (:mod:`pa_osc.signals`): SIGINT, SIGTERM and
SIGHUP end it with one line and exit status 128 + the signal number; a command that has
partial results (a simulation's rows, a sweep's finished rows, the cases run so far)
saves them on the way out and says where.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from pa_osc.errors import PaOscError
from pa_osc.signals import exit_code, signal_name, stop_on_signals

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
    before = len(_fallbacks())
    try:
        with stop_on_signals():
            return _fell_back(args.command, int(args.func(args) or 0), before)
    except KeyboardInterrupt as stop:  # Ctrl-C, SIGTERM, SIGHUP: what was computed is saved
        _fell_back(args.command, 0, before)
        with contextlib.suppress(OSError):  # after SIGHUP the terminal may be gone
            print(f"pa-osc {args.command}: stopped by {signal_name(stop)}", file=sys.stderr)
        return exit_code(stop)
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


def _fallbacks() -> list[Any]:
    """The writes of this process that fell back to the temporary directory."""
    outputs = sys.modules.get("pa_osc.config.outputs")  # never imported: nothing written
    return list(getattr(outputs, "FALLBACKS", ()))


def _fell_back(command: str, code: int, before: int) -> int:
    """``code``, or 1 if a result went to the temporary directory since ``before`` fallbacks
    (one line for each, naming the path asked for, why it failed, and where it is)."""
    fallbacks = _fallbacks()[before:]
    for written in fallbacks:
        print(
            f"pa-osc {command}: error: could not write {written.requested} ({written.error}); "
            f"the result is in {written.path} instead",
            file=sys.stderr,
        )
    return max(code, 1) if fallbacks else code


MESSAGE_CHARS = 1000
"""The longest error message printed: a message quoting a user's value stays short."""


def _short(message: str) -> str:
    """``message`` cut to :data:`MESSAGE_CHARS` characters."""
    return message if len(message) <= MESSAGE_CHARS else f"{message[: MESSAGE_CHARS - 1]}…"


if __name__ == "__main__":
    sys.exit(main())
