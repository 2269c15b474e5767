"""End-effector point tasks of any dimension (2-D for planar robots, 3-D for spatial ones).

The planar tasks of :mod:`pa_osc.core.tasks` stay 2-D (their kernels run on Python
floats); these give the same :class:`~pa_osc.core.tasks.Reference` with d-vectors.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pa_osc.core.tasks import Reference, Task
from pa_osc.errors import ConfigError

__all__ = ["PointSinusoid", "PointTarget", "point_circle"]


def _vector(value: Sequence[float] | np.ndarray, name: str, dim: int | None = None) -> np.ndarray:
    array = np.array(value, dtype=float).reshape(-1)
    if array.shape[0] not in (2, 3) or not np.all(np.isfinite(array)):
        raise ConfigError(f"{name} must be 2 or 3 finite numbers in [m], got {value!r}")
    if dim is not None and array.shape[0] != dim:
        raise ConfigError(f"{name} must have {dim} entries like the center, got {value!r}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class PointTarget(Task):
    """A constant end-effector target x_d in the world frame [m], (d,) (stabilization)."""

    target: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "target", _vector(self.target, "target"))

    def reference(self, t: float) -> Reference:
        """x_d = target, ẋ_d = ẍ_d = 0."""
        zero = np.zeros_like(self.target)
        return Reference(self.target, zero, zero)

    @property
    def is_setpoint(self) -> bool:
        """Always True."""
        return True

    @property
    def dim(self) -> int:
        """Task dimension d."""
        return int(self.target.shape[0])


@dataclass(frozen=True)
class PointSinusoid(Task):
    """x_d,i(t) = center_i + amplitude_i sin(ω t + φ_i), per axis, in the world frame.

    A circle of radius r in the (x, y) plane: amplitude (r, r), phase (π/2, 0)
    (:func:`point_circle`).

    Attributes:
        center: [m], (d,).
        amplitude: [m], (d,).
        omega: ω in [rad/s].
        phase: φ per axis in [rad], (d,) (a number: the same on every axis).
    """

    center: np.ndarray
    amplitude: np.ndarray
    omega: float
    phase: np.ndarray | float = 0.0

    def __post_init__(self) -> None:
        center = _vector(self.center, "center")
        d = center.shape[0]
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "amplitude", _vector(self.amplitude, "amplitude", d))
        phase = np.broadcast_to(np.asarray(self.phase, dtype=float), (d,)).copy()
        if not (np.all(np.isfinite(phase)) and np.isfinite(self.omega)):
            raise ConfigError(f"omega and phase must be finite, got {self.omega!r}, {self.phase!r}")
        phase.setflags(write=False)
        object.__setattr__(self, "phase", phase)
        object.__setattr__(self, "omega", float(self.omega))

    def reference(self, t: float) -> Reference:
        """Position, velocity and acceleration at ``t`` [s]."""
        arg = self.omega * t + np.asarray(self.phase)
        s, c = np.sin(arg), np.cos(arg)
        a, w = self.amplitude, self.omega
        return Reference(self.center + a * s, a * w * c, -a * w * w * s)

    @property
    def dim(self) -> int:
        """Task dimension d."""
        return int(self.center.shape[0])


def point_circle(
    center: Sequence[float] | np.ndarray,
    radius: float,
    omega: float,
    axes: tuple[int, int] = (0, 1),
) -> PointSinusoid:
    """A circle of ``radius`` [m] about ``center`` in the plane of two world ``axes``.

    It starts at center + radius·e_axes[0] and turns from axes[0] towards axes[1] at
    ``omega`` [rad/s].
    """
    center_array = _vector(center, "circle center")
    d = center_array.shape[0]
    if not (np.isfinite(radius) and radius > 0):
        raise ConfigError(f"circle radius must be > 0 [m], got {radius!r}")
    i, j = axes
    if not (0 <= i < d and 0 <= j < d and i != j):
        raise ConfigError(f"circle axes must be two different axes among 0..{d - 1}, got {axes!r}")
    amplitude = np.zeros(d)
    amplitude[[i, j]] = radius
    phase = np.zeros(d)
    phase[i] = np.pi / 2
    return PointSinusoid(center_array, amplitude, omega, phase)
