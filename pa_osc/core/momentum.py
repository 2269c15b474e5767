"""The momentum a law assumes: the velocity it uses for ẋ, J̇x q̇ and Ȧ q̇.

A passive first joint conserves p1 = A q̇ (A = e₁ᵀM) under any motor torque, so
q̇ = P q̇ + A⁺ p1. The paper assumes p1 = 0, i.e. q̇ = P q̇. A law here takes a
``momentum`` mode (docs/mathematics.md, "Non-zero momentum"):

- ``"measured"`` (the default): p1 = A q̇ each step, i.e. the true velocity q̇;
- ``"zero"``: the paper's assumption, the velocity P q̇;
- a number p: the velocity P q̇ + A⁺ p.

All three agree when A q̇ = 0.
"""

from __future__ import annotations

import math

import numpy as np

from pa_osc.errors import ConfigError

__all__ = [
    "MOMENTUM_MODES",
    "MomentumMode",
    "assumed_velocity",
    "check_momentum_mode",
    "velocity_with_momentum",
]

MomentumMode = str | float
MOMENTUM_MODES = ("measured", "zero")


def check_momentum_mode(value: object, name: str = "momentum") -> MomentumMode:
    """``value`` as a momentum mode: ``"measured"``, ``"zero"`` or a finite p1 [kg·m²/s].

    Raises:
        ConfigError: for anything else, naming the allowed values.
    """
    if isinstance(value, str) and value in MOMENTUM_MODES:
        return value
    if (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(float(value))
    ):
        return float(value)
    raise ConfigError(
        f"{name} must be 'measured' (p1 = A q̇ each step), 'zero' (the paper's p1 = 0) "
        f"or a finite momentum p1 in [kg·m²/s], got {value!r}"
    )


def assumed_velocity(
    mode: MomentumMode, dq: np.ndarray, P: np.ndarray, M: np.ndarray
) -> np.ndarray:
    """The joint velocity a law in ``mode`` uses, in [rad/s], (N,).

    Args:
        mode: ``"measured"`` (q̇ itself), ``"zero"`` (P q̇) or p1 (P q̇ + A⁺ p1).
        dq: the measured joint velocity q̇ in [rad/s], (N,).
        P: the projector I − A⁺A, (N, N).
        M: the joint-space inertia (A is its first row), (N, N).
    """
    if mode == "measured":
        return dq
    w = P.dot(dq)
    if mode == "zero":
        return w
    a = M[0]
    w += a * (float(mode) / float(a.dot(a)))  # + A⁺ p
    return w


def velocity_with_momentum(M: np.ndarray, dq: np.ndarray, p1: float) -> np.ndarray:
    """P q̇ + A⁺ p1: ``dq``'s admissible part plus the least-norm velocity with momentum p1.

    Args:
        M: the joint-space inertia at the configuration (A is its first row), (N, N).
        dq: a joint velocity in [rad/s], (N,) (zeros: the least-norm velocity A⁺ p1).
        p1: the momentum in [kg·m²/s].

    Returns:
        a new (N,) velocity in [rad/s] with A q̇ = p1.
    """
    a = np.asarray(M, dtype=float)[0]
    s = float(a.dot(a))
    dq = np.asarray(dq, dtype=float)
    return dq - a * (float(a.dot(dq)) / s) + a * (p1 / s)
