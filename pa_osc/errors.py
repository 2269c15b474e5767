"""The library's exceptions: one root, each message naming the cause and the fix."""

from __future__ import annotations


class PaOscError(Exception):
    """Root of every error this package raises on purpose."""


class ConfigError(PaOscError, ValueError):
    """A configuration file or value is wrong: unknown or missing key, value out of range."""


class ModelError(PaOscError, ValueError):
    """A URDF or Pinocchio model is not a planar, horizontal PA^(N-1) chain."""


class TargetError(PaOscError, ValueError):
    """A task reference cannot be reached by the arm (outside its workspace)."""


class QPError(PaOscError, RuntimeError):
    """The torque QP failed or is infeasible; carries the problem data.

    Attributes:
        problem: the :class:`pa_osc.core.qp.TorqueQPProblem` that was solved, or None.
        status: the solver's status text.
    """

    def __init__(self, message: str, problem: object | None = None, status: str = "") -> None:
        super().__init__(message)
        self.problem = problem
        self.status = status


class RolloutError(PaOscError, ValueError):
    """A rollout file is missing, truncated or of an unknown format."""


class OutputError(PaOscError, ValueError):
    """An output path cannot be written: its folder is missing or read-only, it names a
    folder where a file is meant, or its extension is not one the writer produces."""


PREVIEW_CHARS = 60
"""The longest quote of a user's value in an error message."""


def preview(value: object, limit: int = PREVIEW_CHARS) -> str:
    """``repr(value)`` cut to ``limit`` characters: an error quotes what it was given,
    never the whole of a large value (a pasted array, a nested-alias expansion).

    The repr of a container is built only as far as the preview needs, so quoting a
    value with billions of elements costs no more than quoting a short one.
    """
    text = _bounded_repr(value, limit + 1)
    return text if len(text) <= limit else f"{text[: limit - 1]}…"


def _bounded_repr(value: object, budget: int, depth: int = 0) -> str:
    """A repr of at most about ``budget`` characters (containers walked lazily)."""
    if depth > 8:
        return "…"
    if isinstance(value, (dict, list, tuple)):
        items = value.items() if isinstance(value, dict) else ((None, v) for v in value)
        parts: list[str] = []
        used = 2
        for key, item in items:
            part = _bounded_repr(item, budget, depth + 1)
            if isinstance(value, dict):
                part = f"{_bounded_repr(key, budget, depth + 1)}: {part}"
            parts.append(part)
            used += len(part) + 2
            if used > budget:
                parts.append("…")
                break
        brackets = "{}" if isinstance(value, dict) else "[]" if isinstance(value, list) else "()"
        return brackets[0] + ", ".join(parts) + brackets[1]
    text = repr(value)
    return text if len(text) <= budget else text[:budget]
