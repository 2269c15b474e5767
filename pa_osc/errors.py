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
