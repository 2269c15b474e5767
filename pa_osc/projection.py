"""The projection layer: constrained dynamics of the momentum constraint A(q) q̇ = 0 (DESIGN §3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pa_osc.model import Terms

__all__ = ["ProjectedState", "project"]


@dataclass(frozen=True)
class ProjectedState:
    """The constrained dynamics M̄ q̈ + c̄ = P B u at one state, and the task Jacobian.

    Attributes:
        terms: the :class:`pa_osc.model.Terms` this was computed from.
        A: constraint row, the first row of M, (1, N).
        Adot: its time derivative, the first row of Ṁ, (1, N).
        A_pinv: Moore–Penrose inverse Aᵀ / (A Aᵀ), (N, 1).
        P: null-space projector I − A⁺A (symmetric, idempotent, rank N−1), (N, N).
        Pdot: its time derivative −A⁺ȦP − PȦᵀA⁺ᵀ, (N, N).
        Mbar: constrained inertia P M P + I − P (symmetric positive definite), (N, N).
        cbar: C̄ q̇ = P h + P M Ṗ q̇ + A⁺ Ȧ q̇ in [N·m], (N,).
        J: task Jacobian Jx P, (2, N).
        Jdot: its time derivative J̇x P + Jx Ṗ, (2, N).
        p1: momentum conjugate to q1, A q̇, in [kg·m²/s].
    """

    terms: Terms
    A: np.ndarray
    Adot: np.ndarray
    A_pinv: np.ndarray
    P: np.ndarray
    Pdot: np.ndarray
    Mbar: np.ndarray
    cbar: np.ndarray
    J: np.ndarray
    Jdot: np.ndarray
    p1: float

    @property
    def n(self) -> int:
        """Number of joints N."""
        return self.terms.n

    @property
    def x(self) -> np.ndarray:
        """End-effector position in [m]."""
        return self.terms.x

    @property
    def dx(self) -> np.ndarray:
        """End-effector velocity J q̇ in [m/s] (equal to Jx q̇ along admissible motion)."""
        return self.J @ self.terms.dq

    def sigma_min(self) -> float:
        """Smallest singular value of J: → 0 at a constrained singularity."""
        return float(np.linalg.svd(self.J, compute_uv=False)[-1])


def _frozen(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def project(terms: Terms) -> ProjectedState:
    """Project the dynamics in ``terms`` onto the null space of A (paper §II-B, corrected)."""
    n = terms.n
    dq = terms.dq
    A = terms.M[0:1, :]
    Adot = terms.Mdot[0:1, :]
    A_pinv = A.T / float(A[0] @ A[0])
    eye = np.eye(n)
    P = eye - A_pinv @ A
    P = 0.5 * (P + P.T)
    X = A_pinv @ Adot @ P
    Pdot = -X - X.T
    Mbar = P @ terms.M @ P + eye - P
    Mbar = 0.5 * (Mbar + Mbar.T)
    cbar = P @ terms.h + P @ (terms.M @ (Pdot @ dq)) + A_pinv[:, 0] * float(Adot[0] @ dq)
    J = terms.Jx @ P
    Jdot = terms.dJx @ P + terms.Jx @ Pdot
    return ProjectedState(
        terms=terms,
        A=_frozen(A.copy()),
        Adot=_frozen(Adot.copy()),
        A_pinv=_frozen(A_pinv),
        P=_frozen(P),
        Pdot=_frozen(Pdot),
        Mbar=_frozen(Mbar),
        cbar=_frozen(cbar),
        J=_frozen(J),
        Jdot=_frozen(Jdot),
        p1=float(A[0] @ dq),
    )
