"""Argument types and shared flags of ``pa-osc rig``: each refuses a bad value in one line.

Used by :mod:`pa_osc.cli.rig`; the parser class :class:`OneLineErrors` prints a usage
error as one line (``pa-osc rig run: error: …; see `pa-osc rig run --help```), exit 2.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import NoReturn

__all__ = [
    "OneLineErrors",
    "add_bus",
    "add_emulation",
    "add_request",
    "floats",
    "pair",
    "seconds",
    "silence",
]


class OneLineErrors(argparse.ArgumentParser):
    """A parser whose usage errors are one line on stderr (exit 2), not the whole usage."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}; see `{self.prog} --help`\n")


def seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a duration in seconds, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got {text!r}")
    return value


def pair(text: str) -> tuple[float, float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y in metres, got {text!r}") from None
    if len(values) != 2:
        raise argparse.ArgumentTypeError(f"expected two numbers X,Y, got {text!r}")
    return values[0], values[1]


def floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None


def silence(text: str) -> tuple[str | int, float]:
    target, sep, at = text.partition("@")
    if not sep or not (target.isdigit() or target in ("encoders", "all")):
        raise argparse.ArgumentTypeError(
            f"expected TARGET@T (TARGET a CAN id, 'encoders' or 'all'; T in s), got {text!r}"
        )
    try:
        when = float(at)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected TARGET@T with T a time in seconds, got {text!r}"
        ) from None
    if not (math.isfinite(when) and when >= 0):
        raise argparse.ArgumentTypeError(f"the time T of {text!r} must be ≥ 0 s")
    return (int(target) if target.isdigit() else target), when


def add_bus(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("config", type=Path, help="rig config YAML (configs/rigs/*.yaml)")
    parser.add_argument(
        "--bus",
        choices=["socketcan", "virtual", "udp_multicast"],
        help="python-can interface (default: the config's; 'virtual' with --emulate)",
    )
    parser.add_argument("--channel", help="bus channel (default: the config's, e.g. can0)")


def add_emulation(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--emulate", action="store_true", help="run against the emulated rig in this process"
    )
    parser.add_argument(
        "--stepped",
        action="store_true",
        help="with --emulate: lock-step the twin with the loop (deterministic, faster than "
        "real time)",
    )
    parser.add_argument(
        "--q0", type=floats, help="with --emulate: the twin's initial joint angles [rad], a,b,c"
    )
    parser.add_argument(
        "--no-friction", action="store_true", help="with --emulate: friction-free twin"
    )
    parser.add_argument(
        "--remote-emulator",
        action="store_true",
        help="the emulated rig runs in another process (`pa-osc rig emulate`) on this bus: "
        "read its encoders from the bus instead of SPI",
    )


def add_request(parser: argparse.ArgumentParser) -> None:
    """``--target`` or ``--task``, ``--law``, ``--duration`` (``rig run`` and ``rig plan``)."""
    parser.add_argument("--target", type=pair, help="end-effector set-point X,Y [m]")
    parser.add_argument(
        "--task",
        type=Path,
        metavar="FILE.yaml",
        help="a task file instead of --target: a scenario `task:` section (setpoint, "
        "sinusoid, waypoints), optional `law` and `duration`",
    )
    parser.add_argument(
        "--law",
        choices=["pd", "id"],
        help="pd: PD law (eq. 15, the rig's gains; default); id: inverse dynamics (eq. 20, "
        "the preflight section's gains)",
    )
    parser.add_argument(
        "--duration", type=seconds, help="run length [s] (default: the task file's, or 10)"
    )
