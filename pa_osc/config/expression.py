"""Arithmetic in config values: numbers, ``pi``, ``+ - * /`` and parentheses.

Scenario and sweep fields that may be written as arithmetic (angles ``pi/2``, durations,
tolerances, gains) go through :func:`parse_expression`; nothing is evaluated by
Python's ``eval``.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Callable
from typing import Any

import numpy as np

from pa_osc.config.coerce import FieldError, _is_number
from pa_osc.errors import preview

__all__ = ["expressions", "parse_expression"]


# ------------------------------------------------------------------ expressions
_OPERATORS: dict[type, Callable[..., float]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.USub: operator.neg,
    ast.UAdd: operator.pos,
}


def parse_expression(value: Any, *, where: str = "value") -> float:
    """A number, or an arithmetic expression in ``pi`` such as ``"pi/8"`` or ``"-3*pi/4"``.

    Used for every value a scenario or sweep may write as arithmetic: angles [rad],
    durations [s], tolerances [m], gains. Only numbers, ``pi``, ``+ - * /`` and
    parentheses are allowed; nothing is evaluated by Python's ``eval``. The result is
    finite (ranges are checked by the field that receives it).

    Raises:
        ConfigError: a bool, ``None`` or a list; a string that is not such an
            expression; division by zero or overflow.
    """
    if isinstance(value, (bool, np.bool_)):
        raise FieldError(where, f"expected a number, got {preview(value)}; write e.g. 1.57 or pi/2")
    if _is_number(value):
        result = float(value)
    elif isinstance(value, str):
        result = _evaluate(value, where)
    else:
        raise FieldError(
            where, f"expected a number or an expression like pi/2, got {preview(value)}; write one"
        )
    if not math.isfinite(result):
        raise FieldError(where, f"{preview(value)} is not finite; give a finite number")
    return result


def _evaluate(value: str, where: str) -> float:
    def evaluate(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return evaluate(node.body)
        if (
            isinstance(node, ast.Constant)
            and isinstance(node.value, (int, float))
            and not isinstance(node.value, bool)
        ):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return math.pi
        if isinstance(node, ast.BinOp) and type(node.op) in _OPERATORS:
            return _OPERATORS[type(node.op)](evaluate(node.left), evaluate(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPERATORS:
            return _OPERATORS[type(node.op)](evaluate(node.operand))
        raise FieldError(
            where,
            f"{preview(value)} is not a number or an arithmetic expression in pi "
            "(numbers, pi, + - * / and parentheses); write e.g. 1.57 or pi/2",
        )

    try:
        tree = ast.parse(value.strip(), mode="eval")
    except (SyntaxError, ValueError):
        raise FieldError(where, f"cannot parse {preview(value)}; write e.g. 1.57 or pi/2") from None
    try:
        return evaluate(tree)
    except (ZeroDivisionError, OverflowError) as exc:
        raise FieldError(
            where, f"{preview(value)} has no finite value ({exc}); fix the arithmetic"
        ) from None


def expressions(value: Any, where: str) -> Any:
    """Nested lists of numbers or expressions → the same nesting of floats.

    Lists keep their shape (a ragged list stays ragged, for the receiving field to
    refuse with its own message); any other leaf goes through :func:`parse_expression`.
    """
    if isinstance(value, (list, tuple)):
        return [expressions(item, f"{where}[{i}]") for i, item in enumerate(value)]
    if isinstance(value, np.ndarray):
        return value
    return parse_expression(value, where=where)
