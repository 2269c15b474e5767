"""An independent closed-form model of a planar, horizontal serial chain (plain numpy).

Nothing here touches Pinocchio or URDF: the kinematics follow the tip-position
formulas of docs/mathematics.md ("Conventions") directly, and the dynamics follow
from the kinetic energy

    T = ½ Σᵢ mᵢ |ṗ_cᵢ|² + ½ Σᵢ Iᵢ ωᵢ²,   ṗ_cᵢ = J_cᵢ q̇,   ωᵢ = aᵢ q̇,

with the COM of link i at p_cᵢ = Σ_{k<i} L_k d(θ_k) + cᵢ d(θᵢ) + c_yᵢ e(θᵢ) (cᵢ along
the link, c_yᵢ beside it: e(θ) is the link frame's y axis in the base frame), so that
M = Σ mᵢ J_cᵢᵀ J_cᵢ + Iᵢ aᵢᵀ aᵢ, and (aᵢ being constant) the Lagrange
equations give h = C q̇ = Σ mᵢ J_cᵢᵀ J̇_cᵢ q̇ and Ṁ = Σ mᵢ (J̇_cᵢᵀ J_cᵢ + J_cᵢᵀ J̇_cᵢ).

Angles: θᵢ = q₁ + … + qᵢ (relative joint angles). Link i points along the unit
vector d(θᵢ) in the base frame, where d depends on the convention:

    standard: d(θ) = ( cos θ, sin θ),  ωᵢ = +θ̇ᵢ
    y_cw:     d(θ) = ( sin θ, cos θ),  ωᵢ = −θ̇ᵢ
    y_ccw:    d(θ) = (−sin θ, cos θ),  ωᵢ = +θ̇ᵢ

In all three, d''(θ) = −d(θ), and the link frame's y axis in the base frame is
e(θ) = ±d'(θ), with the sign of ω (the link frame is the base frame turned by the
base yaw ± θ about z), hence e'(θ) = ∓d(θ).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pa_osc.config.robot_params import LinkParams, RobotConfig


def direction(convention: str, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Link directions d(θ), their derivatives d'(θ), and the sign of ω = ±θ̇.

    Args:
        convention: ``standard``, ``y_cw`` or ``y_ccw``.
        theta: absolute link angles θ in [rad], shape (N,).

    Returns:
        ``(d, d_prime, sign)`` with d and d' of shape (N, 2).
    """
    s, c = np.sin(theta), np.cos(theta)
    if convention == "standard":
        return np.stack([c, s], axis=1), np.stack([-s, c], axis=1), 1.0
    if convention == "y_cw":
        return np.stack([s, c], axis=1), np.stack([c, -s], axis=1), -1.0
    if convention == "y_ccw":
        return np.stack([-s, c], axis=1), np.stack([-c, -s], axis=1), 1.0
    raise ValueError(f"unknown convention {convention!r}")


@dataclass(frozen=True)
class ClosedForm:
    """Closed-form terms of the chain at one state (same meaning as :class:`pa_osc.Terms`).

    Attributes:
        M: inertia matrix in [kg·m²], (N, N).
        h: Coriolis/centrifugal vector in [N·m], (N,).
        Mdot: dM/dt along q̇, (N, N).
        x: tip position in [m], (2,).
        Jx: tip Jacobian in [m/rad], (2, N).
        dJx: its time derivative, (2, N).
    """

    M: np.ndarray
    h: np.ndarray
    Mdot: np.ndarray
    x: np.ndarray
    Jx: np.ndarray
    dJx: np.ndarray


def closed_form_terms(
    convention: str,
    masses: Sequence[float],
    lengths: Sequence[float],
    coms: Sequence[float],
    inertias: Sequence[float],
    q: np.ndarray,
    dq: np.ndarray,
    coms_y: Sequence[float] | None = None,
) -> ClosedForm:
    """M, h, Ṁ, x, Jx, J̇x of the planar chain from first principles.

    Args:
        convention: ``standard``, ``y_cw`` or ``y_ccw`` (docs/mathematics.md, "Conventions").
        masses: link masses in [kg].
        lengths: link lengths (joint to next joint, last one to the tip) in [m].
        coms: COM distance along each link from its joint in [m] (any sign, any size).
        inertias: moments of inertia about each COM, about the plane normal, in [kg·m²].
        q: relative joint angles in [rad], shape (N,).
        dq: joint velocities in [rad/s], shape (N,).
        coms_y: COM offset beside each link (the link frame's y) in [m]; None: zeros.
    """
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    n = q.shape[0]
    lengths_arr = np.asarray(lengths, dtype=float)
    theta = np.cumsum(q)
    dtheta = np.cumsum(dq)
    d, dp, sign = direction(convention, theta)
    side = np.zeros(n) if coms_y is None else np.asarray(coms_y, dtype=float)
    # ∂θ_k/∂q_j = 1 for j ≤ k: a lower-triangular ones pattern
    M = np.zeros((n, n))
    h = np.zeros(n)
    Mdot = np.zeros((n, n))
    for i in range(n):
        # COM i: p = Σ_{k<i} L_k d(θ_k) + c_i d(θ_i) + c_y,i e(θ_i),  e = sign d'
        arm = np.append(lengths_arr[:i], coms[i])  # lever of each segment k ≤ i
        Jc = np.zeros((2, n))
        dJc = np.zeros((2, n))
        for j in range(i + 1):
            for k in range(j, i + 1):
                Jc[:, j] += arm[k] * dp[k]
                dJc[:, j] += -arm[k] * d[k] * dtheta[k]  # d/dt d'(θ) = d''(θ) θ̇ = −d θ̇
            # ∂/∂θ_i of c_y sign d'(θ_i) = −c_y sign d(θ_i); its rate −c_y sign d'(θ_i) θ̇_i
            Jc[:, j] += -side[i] * sign * d[i]
            dJc[:, j] += -side[i] * sign * dp[i] * dtheta[i]
        a = np.zeros(n)
        a[: i + 1] = sign
        M += masses[i] * Jc.T @ Jc + inertias[i] * np.outer(a, a)
        h += masses[i] * Jc.T @ (dJc @ dq)
        Mdot += masses[i] * (dJc.T @ Jc + Jc.T @ dJc)
    x = lengths_arr @ d
    Jx = np.zeros((2, n))
    dJx = np.zeros((2, n))
    for j in range(n):
        Jx[:, j] = lengths_arr[j:] @ dp[j:]
        dJx[:, j] = -(lengths_arr[j:] * dtheta[j:]) @ d[j:]
    return ClosedForm(M=M, h=h, Mdot=Mdot, x=x, Jx=Jx, dJx=dJx)


@dataclass(frozen=True)
class ChainParams:
    """Link parameters of a chain, one entry per link (units as in :func:`closed_form_terms`)."""

    masses: tuple[float, ...]
    lengths: tuple[float, ...]
    coms: tuple[float, ...]
    inertias: tuple[float, ...]
    coms_y: tuple[float, ...] | None = None

    @classmethod
    def random(cls, rng: np.random.Generator, n: int, *, anywhere: bool = False) -> ChainParams:
        """Random but well-conditioned parameters; COMs on their link's axis in [0, L], or
        with ``anywhere`` at x in [−L, 2 L] (the first behind its joint, the last beyond
        its end) and y in [−L/2, L/2] (off the axis)."""
        lengths = rng.uniform(0.3, 1.5, n)
        coms = rng.uniform(-1.0, 2.0, n) if anywhere else rng.uniform(0.0, 1.0, n)
        if anywhere:  # at least one behind its joint, one beyond its end
            coms[0], coms[-1] = rng.uniform(-1.0, 0.0), rng.uniform(1.0, 2.0)
        side = rng.uniform(-0.5, 0.5, n) * lengths if anywhere else None
        return cls(
            masses=tuple(float(v) for v in rng.uniform(0.2, 3.0, n)),
            lengths=tuple(float(v) for v in lengths),
            coms=tuple(float(v) for v in coms * lengths),
            inertias=tuple(float(v) for v in rng.uniform(0.01, 0.5, n)),
            coms_y=None if side is None else tuple(float(v) for v in side),
        )

    def terms(self, convention: str, q: np.ndarray, dq: np.ndarray) -> ClosedForm:
        """The closed-form terms of this chain at (q, q̇)."""
        return closed_form_terms(
            convention, self.masses, self.lengths, self.coms, self.inertias, q, dq, self.coms_y
        )

    def config(self, convention: str, *, torque_limit: float = 5.0) -> RobotConfig:
        """A :class:`RobotConfig` with these links (the input the URDF is generated from)."""
        n = len(self.masses)
        side = self.coms_y or (0.0,) * n
        links = tuple(
            LinkParams(mass=m, length=length, com=c, inertia=i, com_y=y)
            for m, length, c, i, y in zip(
                self.masses, self.lengths, self.coms, self.inertias, side, strict=True
            )
        )
        return RobotConfig(
            name=f"random{n}_{convention}",
            convention=convention,
            links=links,
            torque_limits=(torque_limit,) * (n - 1),
        )
