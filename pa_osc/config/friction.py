"""Joint friction in a config: viscous and Coulomb coefficients per joint, base to tip.

One value object, :class:`JointFriction`, and one loader, :meth:`JointFriction.from_mapping`,
shared by the robot config's ``friction:`` key (the model's friction, e.g. identified from
rig logs) and the rig config's ``emulator.friction`` (the twin's friction)::

    friction:          # per joint, base to tip (joint 1 is the passive one)
      viscous: [0.001, 0.001, 0.001]   # [N·m·s/rad], N values or one number for all
      coulomb: 0.005                   # [N·m], N values or one number for all

The friction torque the plant applies is τ_f = b q̇ + c tanh(q̇ / v_s)
(:class:`pa_osc.simulation.Friction`); each coefficient is in
:data:`~pa_osc.config.rules.FRICTION` (≥ 0 and ≤ 1e6).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pa_osc.config.coerce import FieldError, mapping, vector
from pa_osc.config.rules import FRICTION

__all__ = ["FRICTION_KEYS", "JointFriction"]

FRICTION_KEYS = ("viscous", "coulomb")
"""The keys of a ``friction:`` mapping (both optional, default 0)."""


@dataclass(frozen=True)
class JointFriction:
    """Viscous and Coulomb friction per joint (the passive joint first).

    Attributes:
        viscous: b per joint in [N·m·s/rad], (N,), each ≥ 0.
        coulomb: c per joint in [N·m], (N,), each ≥ 0.
    """

    viscous: tuple[float, ...]
    coulomb: tuple[float, ...]

    def __post_init__(self) -> None:
        viscous = vector(self.viscous, "viscous", FRICTION)
        n = len(viscous)
        coulomb = vector(self.coulomb, "coulomb", FRICTION, length=n)
        object.__setattr__(self, "viscous", viscous)
        object.__setattr__(self, "coulomb", coulomb)

    @property
    def n(self) -> int:
        """Number of joints N."""
        return len(self.viscous)

    @classmethod
    def zero(cls, n: int) -> JointFriction:
        """No friction on any of ``n`` joints."""
        return cls(viscous=(0.0,) * n, coulomb=(0.0,) * n)

    @classmethod
    def from_mapping(cls, data: Any, n: int, where: str = "friction") -> JointFriction:
        """Read ``{viscous: ..., coulomb: ...}`` for ``n`` joints (one number broadcasts).

        Keys beyond :data:`FRICTION_KEYS` are the caller's to check (the rig's
        ``emulator.friction`` also takes ``smoothing``).

        Raises:
            FieldError: a value is not a number ≥ 0 or not one per joint; the path is
                ``viscous[i]`` / ``coulomb`` below the caller's ``located`` key.
        """
        raw = mapping(data, where, check=False)
        values = [_per_joint(raw.get(key, 0.0), n, key) for key in FRICTION_KEYS]
        return cls(viscous=values[0], coulomb=values[1])

    def is_zero(self) -> bool:
        """True when every coefficient is zero."""
        return not (any(self.viscous) or any(self.coulomb))

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``(viscous, coulomb)`` as read-only float arrays of shape (N,)."""
        out = []
        for values in (self.viscous, self.coulomb):
            array = np.array(values, dtype=float)
            array.flags.writeable = False
            out.append(array)
        return out[0], out[1]

    def to_mapping(self) -> dict[str, list[float]]:
        """The ``friction:`` mapping that :meth:`from_mapping` reads back."""
        return {"viscous": list(self.viscous), "coulomb": list(self.coulomb)}


def _per_joint(value: Any, n: int, key: str) -> tuple[float, ...]:
    """One number for all ``n`` joints, or exactly ``n`` numbers; messages index the joint."""
    if isinstance(value, Mapping):
        raise FieldError(key, f"expected a number or {n} numbers, got a mapping {dict(value)!r}")
    if isinstance(value, (list, tuple, np.ndarray)):
        if len(value) != n:
            raise FieldError(
                key,
                f"give one number for every joint or exactly {n} (one per joint, base to "
                f"tip, the passive joint first), got {len(value)}",
            )
        return vector(value, key, FRICTION, length=n)
    return vector([value] * n, key, FRICTION, length=n)
