"""Argument types shared by the subcommands: numbers with a range, checked by argparse.

A bad value is reported by argparse as one line, ``pa-osc CMD: error: argument
--opt: <what is wrong and what to give>``, with exit status 2.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

__all__ = ["bounded_float", "bounded_int"]


def bounded_int(minimum: int, what: str) -> Callable[[str], int]:
    """An argparse type: an integer ≥ ``minimum``; ``what`` says what the number means."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not a whole number; give {what} (an integer ≥ {minimum})"
            ) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(
                f"must be ≥ {minimum}, got {value}; give {what} (an integer ≥ {minimum})"
            )
        return value

    parse.__name__ = f"integer ≥ {minimum}"
    return parse


def bounded_float(minimum: float, what: str, *, inclusive: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number > ``minimum`` (≥ with ``inclusive``)."""
    relation = "≥" if inclusive else ">"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not a number; give {what} ({relation} {minimum:g})"
            ) from None
        ok = value >= minimum if inclusive else value > minimum
        if not (math.isfinite(value) and ok):
            raise argparse.ArgumentTypeError(
                f"must be finite and {relation} {minimum:g}, got {text}; give {what}"
            )
        return value

    parse.__name__ = f"number {relation} {minimum:g}"
    return parse
