"""The projection for k cyclic passive coordinates: A(q) v = S M v = 0 (docs/mathematics.md).

A = S M ∈ R^{k×n}, A⁺ = Aᵀ(AAᵀ)⁻¹, P = I − A⁺A, Ȧ = S(C + Cᵀ),
Ṗ = −(A⁺ȦP + (A⁺ȦP)ᵀ), M̄ = PMP + I − P, c̄ = P h + (I − P M) A⁺ Ȧ v,
J = Jx P, J̇ = J̇x P + Jx Ṗ, N_c = M⁻¹ − Sᵀ(S M Sᵀ)⁻¹S (A N_c = 0, N_c = (PMP)⁺).

For k = 1 and S = e₁ᵀ this is :func:`pa_osc.core.projection.project` (which keeps its own
fast kernel); here every matrix is formed, for any k.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pa_osc.core.model import Terms

__all__ = ["CyclicProjectedState", "project_cyclic"]


def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class CyclicProjectedState:
    """The constrained dynamics M̄ v̇ + c̄ = P B u for k passive coordinates, and the task Jacobian.

    Attributes:
        terms: the terms it was computed from.
        passive: the passive velocity indices (S's rows of the identity), (k,).
        A: S M, (k, n).
        Adot: S (C + Cᵀ), (k, n).
        A_pinv: Aᵀ(AAᵀ)⁻¹, (n, k).
        P: I − A⁺A, symmetric idempotent of rank n − k, (n, n).
        Pdot: its time derivative along v, (n, n).
        Mbar: P M P + I − P (symmetric positive definite), (n, n).
        cbar: P h + (I − P M) A⁺ Ȧ v in [N·m], (n,), for every momentum.
        J: Jx P, (d, n).
        Jdot: J̇x P + Jx Ṗ, (d, n).
        Minv: M⁻¹, (n, n).
        Nc: constrained inverse inertia M⁻¹ − Sᵀ(S M Sᵀ)⁻¹S, (n, n).
        momentum: A v, the passive momenta, (k,).
    """

    terms: Terms
    passive: tuple[int, ...]
    A: np.ndarray
    Adot: np.ndarray
    A_pinv: np.ndarray
    P: np.ndarray
    Pdot: np.ndarray
    Mbar: np.ndarray
    cbar: np.ndarray
    J: np.ndarray
    Jdot: np.ndarray
    Minv: np.ndarray
    Nc: np.ndarray
    momentum: np.ndarray

    @property
    def k(self) -> int:
        """Number of passive coordinates."""
        return len(self.passive)

    @property
    def x(self) -> np.ndarray:
        """End-effector position in [m], (d,)."""
        return self.terms.x

    @property
    def dx(self) -> np.ndarray:
        """End-effector velocity Jx v in [m/s], (d,)."""
        return self.terms.Jx.dot(self.terms.dq)

    def sigma_min(self) -> float:
        """Smallest singular value of J (→ 0 at a constrained singularity)."""
        return float(np.linalg.svd(self.J, compute_uv=False)[-1])


def project_cyclic(terms: Terms, passive: Sequence[int]) -> CyclicProjectedState:
    """Project the dynamics in ``terms`` onto the null space of A = S M.

    Args:
        terms: M, C, Jx, J̇x at one state (from a robot model's ``terms``).
        passive: the velocity indices of the k passive coordinates.
    """
    passive = tuple(int(i) for i in passive)
    M, C, v, Jx = terms.M, terms.C, terms.dq, terms.Jx
    n = M.shape[0]
    rows = list(passive)
    A = M[rows].copy()
    Adot = (C + C.T)[rows]
    AAt = A.dot(A.T)
    A_pinv = np.linalg.solve(AAt, A).T  # Aᵀ(AAᵀ)⁻¹ (AAᵀ symmetric)
    P = np.eye(n) - A_pinv.dot(A)
    P = 0.5 * (P + P.T)
    X = A_pinv.dot(Adot.dot(P))
    Pdot = -(X + X.T)
    PMP = P.dot(M).dot(P)
    Mbar = 0.5 * (PMP + PMP.T) + (np.eye(n) - P)
    h = C.dot(v)
    g = A_pinv.dot(Adot.dot(v))  # A⁺ Ȧ v
    cbar = P.dot(h) + g - P.dot(M.dot(g))
    J = Jx.dot(P)
    Jdot = terms.dJx.dot(P) + Jx.dot(Pdot)
    Minv = terms.Minv  # the terms' own (Cholesky of M), computed once
    Nc = Minv.copy()
    Nc[np.ix_(rows, rows)] -= np.linalg.inv(M[np.ix_(rows, rows)])  # − Sᵀ(SMSᵀ)⁻¹S
    Nc = 0.5 * (Nc + Nc.T)
    arrays = (A, Adot, A_pinv, P, Pdot, Mbar, cbar, J, Jdot, Minv, Nc, A.dot(v))
    return CyclicProjectedState(terms, passive, *(_frozen(np.array(a)) for a in arrays))
