"""One coercion layer for every schema: numbers with bounds, integers, choices, vectors.

Every function takes the raw value and ``where``, the key path it came from, and
returns a plain Python value or raises :class:`FieldError`, a
:class:`~pa_osc.errors.ConfigError` whose message names where, what was given, the
allowed range and the fix. The rules are the same everywhere:

* a number is an ``int`` or ``float`` (numpy scalars too), finite and inside its
  :class:`Range`; booleans and strings are **not** numbers (``true`` is not 1 kg, and
  ``"1.0"`` is a string). Fields that take arithmetic (``pi/2``) parse strings
  explicitly through :func:`~pa_osc.config.expression.parse_expression` first;
* an integer is an ``int`` (not a bool, not ``2.0``);
* a vector has a fixed length (or any), each element a number in the range;
* a per-joint value is one number for every joint or exactly one per joint;
* a mapping has its required keys and no others (:func:`check_keys`).

Value objects call these in ``__post_init__`` with the key as ``where``; loaders wrap
the construction in :func:`located` so that the file and the enclosing key are put in
front of the message.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

from pa_osc.errors import ConfigError, preview

__all__ = [
    "ANY",
    "FieldError",
    "Range",
    "check_keys",
    "flag",
    "integer",
    "join",
    "located",
    "mapping",
    "number",
    "one_of",
    "per_joint",
    "text",
    "vector",
]


# ---------------------------------------------------------------------- errors
class FieldError(ConfigError):
    """A value that breaks its rule, with the key path kept apart from the problem.

    Attributes:
        path: the key path inside the file, e.g. ``links[1].mass``.
        problem: what is wrong, what was given, the allowed range and the fix.
        source: the file (or object) the value belongs to, or ``""``.
    """

    def __init__(self, path: str, problem: str, source: str = "") -> None:
        self.path = path
        self.problem = problem
        self.source = source
        head = ": ".join(part for part in (source, path) if part)
        super().__init__(f"{head}: {problem}" if head else problem)

    def inside(self, parent: str, source: str = "") -> FieldError:
        """The same error one level down: ``parent`` before the path, ``source`` in front."""
        return FieldError(join(parent, self.path), self.problem, source or self.source)


def join(parent: str, key: str) -> str:
    """``parent.key`` (or ``parent[i]``): a key path one level down."""
    if not parent or not key:
        return parent or key
    return f"{parent}{'' if key.startswith('[') else '.'}{key}"


@contextmanager
def located(source: str, parent: str = "") -> Iterator[None]:
    """Put ``source`` (the file) and ``parent`` (the enclosing key) in front of errors.

    A :class:`FieldError` keeps its own path below ``parent``; any other
    :class:`~pa_osc.errors.ConfigError` (e.g. from a core object) gets the prefix once.
    """
    try:
        yield
    except FieldError as exc:
        raise exc.inside(parent, source) from None
    except ConfigError as exc:
        head = ": ".join(part for part in (source, parent) if part)
        if head and not str(exc).startswith(source or parent):
            raise ConfigError(f"{head}: {exc}") from None
        raise


# ---------------------------------------------------------------------- ranges
@dataclass(frozen=True)
class Range:
    """An interval of allowed values with its unit and the fix to suggest.

    Attributes:
        low: lower bound, or None for none.
        high: upper bound, or None for none.
        low_open: the lower bound itself is excluded (``> low``).
        high_open: the upper bound itself is excluded (``< high``).
        unit: the unit, e.g. ``"kg"`` (shown as ``[kg]``).
        fix: what the user should give, e.g. ``"give the link mass in [kg]"``.
    """

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    unit: str = ""
    fix: str = ""

    def contains(self, value: float) -> bool:
        """Whether the finite ``value`` lies in the interval."""
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            return False
        return not (
            self.high is not None and (value > self.high or (self.high_open and value == self.high))
        )

    def describe(self) -> str:
        """``"> 0 and ≤ 1e+06 [kg]"``: the interval as text."""
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '≥'} {self.low:g}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '≤'} {self.high:g}")
        text = " and ".join(parts)
        if self.unit:
            text = f"{text} [{self.unit}]" if text else f"[{self.unit}]"
        return text

    def advice(self) -> str:
        """The fix: the range's own text, or a generic one naming the interval."""
        if self.fix:
            return self.fix
        described = self.describe()
        return f"give a number {described}" if described else "give a finite number"


ANY = Range()
"""Any finite number."""


# --------------------------------------------------------------------- scalars
def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def _not_a_number(value: Any, where: str, expected: str, fix: str) -> FieldError:
    if isinstance(value, (bool, np.bool_)):
        reason = " (a boolean is not a number)"
    elif isinstance(value, str):
        reason = " (a string is not a number; drop the quotes)"
    else:
        reason = ""
    return FieldError(where, f"expected {expected}, got {preview(value)}{reason}; {fix}")


def number(value: Any, where: str, rule: Range = ANY) -> float:
    """``value`` as a finite float inside ``rule``.

    Raises:
        FieldError: a bool, a string, anything else that is not a number, a NaN or
            infinity, or a number outside ``rule``.
    """
    if not _is_number(value):
        raise _not_a_number(value, where, "a number", rule.advice())
    result = float(value)
    if not math.isfinite(result) or not rule.contains(result):
        described = rule.describe()
        wanted = f"a finite number {described}" if described else "a finite number"
        raise FieldError(where, f"must be {wanted}, got {preview(value)}; {rule.advice()}")
    return result


def integer(value: Any, where: str, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an int in ``low..high`` (a bool or ``2.0`` is refused)."""
    if low is not None and high is not None:
        span = f"in {low}..{high}"
    elif low is not None:
        span = f"≥ {low}"
    elif high is not None:
        span = f"≤ {high}"
    else:
        span = ""
    fix = f"give a whole number {span}".rstrip()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise _not_a_number(value, where, "a whole number", fix)
    result = int(value)
    if (low is not None and result < low) or (high is not None and result > high):
        verb = "lie" if low is not None and high is not None else "be"
        raise FieldError(where, f"must {verb} {span}, got {result}; {fix}")
    return result


def one_of(value: Any, allowed: Sequence[Any], where: str) -> Any:
    """``value`` if it is one of ``allowed`` (compared by type and value)."""
    for option in allowed:
        if type(value) is type(option) and value == option:
            return value
    choices = ", ".join(str(option) for option in allowed)
    raise FieldError(where, f"{preview(value)} is not one of {choices}; give one of {choices}")


def flag(value: Any, where: str) -> bool:
    """``value`` if it is a boolean (``true``/``false``), never a number or string."""
    if not isinstance(value, (bool, np.bool_)):
        raise FieldError(where, f"expected true or false, got {preview(value)}; write one of them")
    return bool(value)


def text(value: Any, where: str, *, empty: bool = True) -> str:
    """``value`` if it is a string (and not empty unless ``empty``)."""
    if not isinstance(value, str) or (not empty and not value):
        raise FieldError(where, f"expected a non-empty text, got {preview(value)}; quote it")
    return value


# --------------------------------------------------------------------- vectors
def _items(value: Any) -> list[Any] | None:
    if isinstance(value, np.ndarray):
        return list(value) if value.ndim == 1 else None
    if isinstance(value, (list, tuple)):
        return list(value)
    return None


def vector(
    value: Any, where: str, rule: Range = ANY, *, length: int | None = None
) -> tuple[float, ...]:
    """A list of numbers, each in ``rule``; exactly ``length`` of them unless None."""
    items = _items(value)
    count = "numbers" if length is None else f"{length} numbers"
    if items is None:
        raise FieldError(where, f"expected a list of {count}, got {preview(value)}; write [a, b]")
    if length is not None and len(items) != length:
        raise FieldError(
            where, f"expected {count}, got {len(items)}; give exactly {length}, one per entry"
        )
    return tuple(number(item, f"{where}[{i}]", rule) for i, item in enumerate(items))


def per_joint(
    value: Any,
    count: int,
    where: str,
    rule: Range = ANY,
    *,
    first_joint: int | None = None,
    what: str = "joint",
) -> tuple[float, ...]:
    """One number for every joint, or exactly ``count`` numbers (one per joint).

    Args:
        first_joint: the 1-based number of the first joint, to name the joint in a
            message (``torque_limit[1] (joint 3)``); None names only the index.
        what: what one entry is per, for the message (``"active joint"``).
    """
    items = _items(value)
    if items is None:
        items = [value] * count
        labels = [where] * count
    else:
        if len(items) != count:
            raise FieldError(
                where,
                f"give one number or exactly {count} (one per {what}), got {len(items)}",
            )
        labels = [
            f"{where}[{i}]" + ("" if first_joint is None else f" (joint {i + first_joint})")
            for i in range(count)
        ]
    return tuple(number(item, label, rule) for item, label in zip(items, labels, strict=True))


# --------------------------------------------------------------------- mappings
def check_keys(
    data: Mapping[str, Any],
    *,
    required: Sequence[str],
    optional: Sequence[str] = (),
    where: str,
) -> None:
    """Refuse unknown and missing keys, naming the place, the key and the allowed keys."""
    allowed = list(dict.fromkeys([*required, *optional]))
    for key in data:
        if key not in allowed:
            raise ConfigError(
                f"{where}: unknown key {key!r}; allowed keys are {', '.join(allowed)}"
            )
    for key in required:
        if key not in data:
            raise ConfigError(f"{where}: missing required key {key!r}; add it")


def mapping(
    value: Any,
    where: str,
    *,
    required: Sequence[str] = (),
    optional: Sequence[str] = (),
    check: bool = True,
) -> Mapping[str, Any]:
    """``value`` if it is a mapping with the ``required`` keys and no keys beyond ``optional``.

    Args:
        check: False to check only that it is a mapping (the keys are checked elsewhere).
    """
    if not isinstance(value, Mapping):
        keys = ", ".join([*required, *optional])
        hint = f" with keys {keys}" if keys else ""
        raise ConfigError(
            f"{where}: expected a mapping{hint}, got {type(value).__name__} {preview(value)}"
        )
    if check:
        check_keys(value, required=required, optional=optional, where=where)
    return value
