"""The projection layer: constrained dynamics of the momentum constraint A(q) q̇ = 0 (DESIGN §3)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from pa_osc.core.model import Terms

__all__ = ["ProjectedState", "project"]


@dataclass(frozen=True, init=False)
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

    :func:`project` computes P, J and p1 at once, A (a copy of M's first row) on first
    access, and the other fields (Ȧ, A⁺, Ṗ, M̄, c̄, J̇) together on first access, from
    the same read-only terms: a law that needs only J (PD, eq. 15) does not pay for M̄
    and c̄. Every field reads the same either way; constructing the class directly
    takes all fields.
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

    def __init__(
        self,
        terms: Terms,
        A: np.ndarray,
        Adot: np.ndarray,
        A_pinv: np.ndarray,
        P: np.ndarray,
        Pdot: np.ndarray,
        Mbar: np.ndarray,
        cbar: np.ndarray,
        J: np.ndarray,
        Jdot: np.ndarray,
        p1: float,
    ) -> None:
        # written straight into __dict__: the same frozen instance the generated
        # __init__ builds through object.__setattr__, field by field, at twice the cost
        self.__dict__.update(
            terms=terms,
            A=A,
            Adot=Adot,
            A_pinv=A_pinv,
            P=P,
            Pdot=Pdot,
            Mbar=Mbar,
            cbar=cbar,
            J=J,
            Jdot=Jdot,
            p1=p1,
        )

    @classmethod
    def _partial(
        cls, terms: Terms, P: np.ndarray, J: np.ndarray, p1: float, uu: np.ndarray
    ) -> ProjectedState:
        """A state whose remaining fields :meth:`_complete` fills on first access."""
        state = cls.__new__(cls)
        state.__dict__.update(terms=terms, P=P, J=J, p1=p1, _uu=uu)
        return state

    def __getattr__(self, name: str) -> np.ndarray:
        # called only for attributes not in __dict__: the deferred fields of project()
        fields = self.__dict__
        if name == "A" and "terms" in fields:
            A = fields["terms"].M[0:1].copy()  # a copy: it must not alias the terms
            A.setflags(write=False)
            fields["A"] = A
            return A
        if name in _DEFERRED and "_uu" in fields:
            fields.update(_complete(fields["terms"], fields["P"], fields["_uu"]))
            del fields["_uu"]
            return fields[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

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
        """Smallest singular value of J: → 0 at a constrained singularity.

        J is 2×N, so σ_min² is the smaller eigenvalue of the 2×2 G = J Jᵀ, in closed
        form: λ_min = det G / λ_max (no cancellation; accurate to round-off while
        σ_min ≳ 1e-8 σ_max, far below any singularity threshold).
        """
        J = self.J
        (a, b), (_, d) = J.dot(J.T).tolist()
        lam_max = 0.5 * (a + d) + math.hypot(0.5 * (a - d), b)
        if lam_max <= 0.0:
            return 0.0
        return math.sqrt(max((a * d - b * b) / lam_max, 0.0))


@functools.cache
def _identity(n: int) -> np.ndarray:
    eye = np.eye(n)
    eye.setflags(write=False)
    return eye


_DEFERRED = frozenset(("Adot", "A_pinv", "Pdot", "Mbar", "cbar", "Jdot"))


def project(terms: Terms) -> ProjectedState:
    """Project the dynamics in ``terms`` onto the null space of A (paper §II-B, corrected).

    With u = Aᵀ/‖A‖ the constraint's unit normal, P = I − u uᵀ (exactly symmetric)
    and I − P = u uᵀ; every product is a vector or matrix product (no inverse).
    P, J and p1 are computed here, the rest on first access (see
    :class:`ProjectedState`).
    """
    M = terms.M
    a = M[0]  # A as a vector
    u = a * (1.0 / math.sqrt(float(a.dot(a))))
    uu = u[:, None] * u  # I − P
    P = _identity(a.shape[0]) - uu
    J = terms.Jx.dot(P)
    P.setflags(write=False)
    J.setflags(write=False)
    return ProjectedState._partial(terms, P, J, float(a.dot(terms.dq)), uu)


def _complete(terms: Terms, P: np.ndarray, uu: np.ndarray) -> dict[str, np.ndarray]:
    """Ȧ, A⁺, Ṗ, M̄, c̄ and J̇ for a state whose P = I − uu was computed by :func:`project`."""
    M, Mdot, dq, Jx = terms.M, terms.Mdot, terms.dq, terms.Jx
    a, adot = M[0], Mdot[0]  # A and Ȧ as vectors
    s = float(a.dot(a))  # A Aᵀ
    A_pinv = a[:, None] / s
    # Ṗ = −(X + Xᵀ), X = A⁺ Ȧ P
    X = A_pinv * adot.dot(P)
    Pdot = X + X.T
    np.negative(Pdot, out=Pdot)
    # M̄ = P M P + I − P, symmetrized exactly
    PMP = P.dot(M.dot(P))
    Mbar = PMP + PMP.T
    Mbar *= 0.5
    Mbar += uu
    # c̄ = P (h + M Ṗ q̇) + A⁺ Ȧ q̇
    r = M.dot(Pdot.dot(dq))
    r += terms.h
    cbar = P.dot(r)
    cbar += a * (float(adot.dot(dq)) / s)
    Jdot = terms.dJx.dot(P)
    Jdot += Jx.dot(Pdot)
    fields = {
        "Adot": Mdot[0:1].copy(),  # a copy: it must not alias the terms
        "A_pinv": A_pinv,
        "Pdot": Pdot,
        "Mbar": Mbar,
        "cbar": cbar,
        "Jdot": Jdot,
    }
    for array in fields.values():
        array.setflags(write=False)
    return fields
