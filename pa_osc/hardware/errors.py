"""Errors of the hardware layer: all subclass :class:`pa_osc.errors.PaOscError`."""

from __future__ import annotations

from pa_osc.errors import PaOscError

__all__ = ["RigError", "RigFault"]


class RigError(PaOscError, RuntimeError):
    """The rig cannot be used as asked: a bus, encoder or codec problem, with the fix."""


class RigFault(RigError):  # noqa: N818 - a fault, named as the brief and the docs do
    """A fault during a run that stopped the motors.

    Attributes:
        kind: ``"stale"``, ``"envelope"``, ``"qp"``, ``"interrupt"``, ``"exception"``,
            ``"encoder"`` or ``"bus"``.
        device: the device or joint at fault (e.g. ``"motor joint2 (VESC id 23)"``), or "".
        t: the run time of the fault in [s], or None.
    """

    def __init__(self, message: str, *, kind: str, device: str = "", t: float | None = None):
        super().__init__(message)
        self.kind = kind
        self.device = device
        self.t = t
