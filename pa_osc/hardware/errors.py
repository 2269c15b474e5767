"""Errors of the hardware layer: all subclass :class:`pa_osc.errors.PaOscError`."""

from __future__ import annotations

import enum
from collections.abc import Mapping
from typing import Any

from pa_osc.errors import PaOscError

__all__ = ["FaultKind", "RigError", "RigFault"]


class RigError(PaOscError, RuntimeError):
    """The rig cannot be used as asked: a bus, encoder or codec problem, with the fix."""


class FaultKind(str, enum.Enum):
    """What stopped a run. A ``str``, so ``fault.kind == "stale"`` reads naturally."""

    STALE = "stale"
    """An encoder sample or a VESC STATUS older than ``staleness_timeout``."""
    ENVELOPE = "envelope"
    """A joint position or velocity outside the safety envelope."""
    QP = "qp"
    """The torque QP did not solve, or the controller returned non-finite torques."""
    ENCODER = "encoder"
    """An encoder answered with a parity error or its error flag."""
    BUS = "bus"
    """A CAN bus error (send failed, bus down)."""
    EXCEPTION = "exception"
    """Any other exception in the loop (a bug, or a hook that raised)."""
    SIGNAL = "signal"
    """The operator or the system asked to stop: Ctrl-C (SIGINT), SIGTERM or SIGHUP."""

    def __str__(self) -> str:
        return self.value


class RigFault(RigError):  # noqa: N818 - a fault, named as the docs do
    """A fault during a run that stopped the motors.

    Attributes:
        kind: the :class:`FaultKind` (compares equal to its string, e.g. ``"stale"``).
        device: the device or joint at fault (e.g. ``"motor joint2 (VESC id 23)"``), or "".
        t: the run time of the fault in [s], or None.
        evidence: the numbers behind the verdict (sample age and timeout, the joint's
            value and limits, the QP status, the signal, the file and line…), JSON-ready.
    """

    def __init__(
        self,
        message: str,
        *,
        kind: FaultKind | str,
        device: str = "",
        t: float | None = None,
        evidence: Mapping[str, Any] | None = None,
    ):
        super().__init__(message)
        self.kind = FaultKind(kind)
        self.device = device
        self.t = t
        self.evidence: dict[str, Any] = dict(evidence or {})

    def as_dict(self) -> dict[str, Any]:
        """The fault for a log's metadata: kind, device, time, message and evidence."""
        return {
            "kind": self.kind.value,
            "device": self.device,
            "t": self.t,
            "message": str(self),
            "evidence": dict(self.evidence),
        }
