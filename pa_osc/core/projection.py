"""The projection layer: constrained dynamics of the momentum constraint A(q) v = S M v = p.

S selects the k passive coordinates (:attr:`Terms.passive <pa_osc.core.model.Terms>`);
their momenta p are conserved, and the formulas hold for every p, the paper's p1 = 0
included. A = S M, A⁺ = Aᵀ(AAᵀ)⁻¹, P = I − A⁺A, Ȧ = S(C + Cᵀ), Ṗ = −(A⁺ȦP + (A⁺ȦP)ᵀ),
M̄ = PMP + I − P, c̄ = P h + (I − P M) A⁺ Ȧ v, J = Jx P, J̇ = J̇x P + Jx Ṗ and
N_c = M⁻¹ − Sᵀ(S M Sᵀ)⁻¹S. One :func:`project` for every k; for the PA^(N-1) arm
(S = e₁ᵀ) its branch uses the closed forms of a single row (no inverse formed). See
docs/mathematics.md, "Projection", "Non-zero momentum" and "Cyclic passive coordinates".
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pa_osc.core.model import Terms

__all__ = [
    "ProjectedState",
    "project",
    "projector",
    "sigma_min",
    "sigma_min_batch",
    "sigma_min_of_gram",
]


@functools.cache
def _identity(n: int) -> np.ndarray:
    eye = np.eye(n)
    eye.setflags(write=False)
    return eye


def projector(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """P = I − A⁺A for A = e₁ᵀM, and I − P, as fresh arrays (N, N).

    With u = Aᵀ/‖A‖ the constraint's unit normal, I − P = u uᵀ and P = I − u uᵀ are
    exactly symmetric; no inverse is formed. The control step and :func:`project`
    both compute P here, so they agree to the bit.
    """
    a = M[0]  # A as a vector
    u = a * (1.0 / math.sqrt(float(a.dot(a))))
    uu = u[:, None] * u
    return _identity(a.shape[0]) - uu, uu


def sigma_min(J: np.ndarray) -> float:
    """Smallest singular value of a d×N task Jacobian: → 0 at a constrained singularity.

    For d = 2, σ_min² is the smaller eigenvalue of the 2×2 G = J Jᵀ, in closed form:
    λ_min = det G / λ_max (no cancellation; accurate to round-off while
    σ_min ≳ 1e-8 σ_max, far below any singularity threshold); otherwise an SVD.
    """
    if J.shape[0] != 2:
        return float(np.linalg.svd(J, compute_uv=False)[-1])
    (a, b), (_, d) = J.dot(J.T).tolist()
    return sigma_min_of_gram(a, b, d)


def sigma_min_batch(Jx: np.ndarray, a: np.ndarray) -> np.ndarray:
    """σ_min(J) of many states at once, J = Jx P with P = I − a aᵀ/‖a‖² (a = A = M's first row).

    J Jᵀ = Jx Jxᵀ − (Jx a)(Jx a)ᵀ/‖a‖², then :func:`sigma_min`'s closed form per state.

    Args:
        Jx: translational Jacobians, (T, 2, N).
        a: first rows of M, (T, N).

    Returns:
        σ_min per state, (T,).
    """
    b = np.einsum("tij,tj->ti", Jx, a)  # Jx a
    s = 1.0 / np.einsum("tj,tj->t", a, a)
    gram = np.einsum("tij,tkj->tik", Jx, Jx) - b[:, :, None] * b[:, None, :] * s[:, None, None]
    g00, g01, g11 = gram[:, 0, 0], gram[:, 0, 1], gram[:, 1, 1]
    lam_max = 0.5 * (g00 + g11) + np.hypot(0.5 * (g00 - g11), g01)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam_min = np.where(lam_max > 0.0, (g00 * g11 - g01 * g01) / lam_max, 0.0)
    return np.sqrt(np.maximum(lam_min, 0.0))


def sigma_min_of_gram(a: float, b: float, d: float) -> float:
    """σ_min of a 2×N J from its Gram matrix J Jᵀ = [[a, b], [b, d]] (see :func:`sigma_min`)."""
    lam_max = 0.5 * (a + d) + math.hypot(0.5 * (a - d), b)
    if lam_max <= 0.0:
        return 0.0
    return math.sqrt(max((a * d - b * b) / lam_max, 0.0))


def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class ProjectedState:
    """The constrained dynamics M̄ q̈ + c̄ = P B u at one state, and the task Jacobian.

    :func:`project` computes P, J and p1 from the terms; the other quantities are
    derived on first access (``functools.cached_property``: a law that reads only J,
    such as PD, eq. 15, does not pay for M̄ and c̄). Each is a pure function of the
    terms, so it reads the same whenever it is read, and a copy or pickle computes it
    the same way. Arrays are read-only.

    Attributes:
        terms: the terms this was computed from (their ``passive`` is S).
        P: null-space projector I − A⁺A (symmetric, idempotent, rank nv − k), (nv, nv).
        J: task Jacobian Jx P in [m/rad], (d, nv).
        p1: the first passive momentum (A q̇ of a PA^(N-1) arm, conjugate to q1), in
            [kg·m²/s]; :attr:`momentum` has all k.
    """

    terms: Terms
    P: np.ndarray
    J: np.ndarray
    p1: float

    @property
    def passive(self) -> tuple[int, ...]:
        """The passive velocity indices (S's rows of the identity), (k,)."""
        return self.terms.passive

    @property
    def k(self) -> int:
        """Number of passive coordinates."""
        return len(self.terms.passive)

    @functools.cached_property
    def A(self) -> np.ndarray:
        """Constraint rows S M, (k, nv) (a copy)."""
        return _frozen(self.terms.M[list(self.passive)].copy())

    @functools.cached_property
    def momentum(self) -> np.ndarray:
        """The passive momenta A v, (k,) (p1 first)."""
        return _frozen(self.A.dot(self.terms.dq))

    @functools.cached_property
    def _dynamics(self) -> dict[str, np.ndarray]:
        if self.passive == (0,):
            # I − P = u uᵀ as projector() forms it (the same bits as when P was formed)
            return _complete(self.terms, self.P, projector(self.terms.M)[1])
        return _complete_rows(self.terms, self.P, self.passive)

    @functools.cached_property
    def Adot(self) -> np.ndarray:
        """Time derivative of A, S Ṁ, (k, nv)."""
        return self._dynamics["Adot"]

    @functools.cached_property
    def A_pinv(self) -> np.ndarray:
        """Moore–Penrose inverse Aᵀ(A Aᵀ)⁻¹, (nv, k)."""
        return self._dynamics["A_pinv"]

    @functools.cached_property
    def Pdot(self) -> np.ndarray:
        """Time derivative of P, −A⁺ȦP − PȦᵀA⁺ᵀ, (nv, nv)."""
        return self._dynamics["Pdot"]

    @functools.cached_property
    def Mbar(self) -> np.ndarray:
        """Constrained inertia P M P + I − P (symmetric positive definite), (nv, nv)."""
        return self._dynamics["Mbar"]

    @functools.cached_property
    def Minv(self) -> np.ndarray:
        """M⁻¹, (nv, nv): the terms' own (Cholesky of M)."""
        return self.terms.Minv

    @functools.cached_property
    def Nc(self) -> np.ndarray:
        """Constrained inverse inertia M⁻¹ − Sᵀ(S M Sᵀ)⁻¹S, (nv, nv) (A N_c = 0, N_c = (PMP)⁺)."""
        rows = list(self.passive)
        M = self.terms.M
        Nc = np.array(self.terms.Minv)
        Nc[np.ix_(rows, rows)] -= np.linalg.inv(M[np.ix_(rows, rows)])  # − Sᵀ(SMSᵀ)⁻¹S
        return _frozen(0.5 * (Nc + Nc.T))

    @functools.cached_property
    def cbar(self) -> np.ndarray:
        """C̄ q̇ = P h + (I − P M) A⁺ Ȧ q̇ in [N·m], (nv,), valid for every momentum.

        At p1 = 0 it equals the paper's P h + P M Ṗ q̇ + A⁺ Ȧ q̇ (docs/mathematics.md,
        "Non-zero momentum").
        """
        return self._dynamics["cbar"]

    def bias_at(self, velocity: np.ndarray) -> np.ndarray:
        """c̄ for a law that assumes the joint velocity ``velocity`` [rad/s] in Ȧ q̇.

        P h + (I − P M) A⁺ Ȧ v in [N·m], (N,), with h and Ȧ of the measured state;
        ``bias_at(terms.dq)`` is :attr:`cbar`. A new array.
        """
        M = self.terms.M
        if self.passive == (0,):
            a = M[0]
            g = a * (float(self.terms.Mdot[0].dot(velocity)) / float(a.dot(a)))  # A⁺ Ȧ v
        else:
            g = self.A_pinv.dot(self.Adot.dot(velocity))
        return self.P.dot(self.terms.h - M.dot(g)) + g

    @functools.cached_property
    def Jdot(self) -> np.ndarray:
        """Time derivative of J, J̇x P + Jx Ṗ, (d, nv)."""
        return self._dynamics["Jdot"]

    @property
    def n(self) -> int:
        """Number of velocity coordinates nv (N joints for an arm)."""
        return self.terms.n

    @property
    def x(self) -> np.ndarray:
        """End-effector position in [m]."""
        return self.terms.x

    @property
    def dx(self) -> np.ndarray:
        """End-effector velocity Jx q̇ in [m/s] (J q̇ = Jx P q̇ only when p1 = 0)."""
        return self.terms.Jx @ self.terms.dq

    def sigma_min(self) -> float:
        """Smallest singular value of J (see :func:`sigma_min`)."""
        return sigma_min(self.J)

    def __getstate__(self) -> dict[str, Any]:
        # the fields only: derived values are recomputed (identically) after a copy
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        # a copy is as read-only as the original (pickle hands back writeable arrays)
        for name, value in state.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)


def project(terms: Terms) -> ProjectedState:
    """Project the dynamics in ``terms`` onto the null space of A = S M (paper §II-B, corrected).

    See docs/mathematics.md, "Projection" and "Cyclic passive coordinates". P, J and p1
    are computed here, the rest on first access (see :class:`ProjectedState`). For
    S = e₁ᵀ (a PA^(N-1) arm) P is the closed form of :func:`projector`; for any other
    passive set P = I − A⁺A with A⁺ = Aᵀ(AAᵀ)⁻¹, symmetrized.
    """
    M, passive = terms.M, terms.passive
    if passive == (0,):
        P = projector(M)[0]
    else:
        A = M[list(passive)]
        A_pinv = np.linalg.solve(A.dot(A.T), A).T  # Aᵀ(AAᵀ)⁻¹ (AAᵀ symmetric)
        P = _identity(M.shape[0]) - A_pinv.dot(A)
        P = 0.5 * (P + P.T)
    J = terms.Jx.dot(P)
    P.setflags(write=False)
    J.setflags(write=False)
    return ProjectedState(terms, P, J, float(M[passive[0]].dot(terms.dq)))


def _complete(terms: Terms, P: np.ndarray, uu: np.ndarray) -> dict[str, np.ndarray]:
    """Ȧ, A⁺, Ṗ, M̄, c̄ and J̇ for a state whose P = I − uu was computed by :func:`projector`."""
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
    # c̄ = P (h − M g) + g, g = A⁺ Ȧ q̇: P h + (I − P M) A⁺ Ȧ q̇, for every p1
    g = a * (float(adot.dot(dq)) / s)
    r = terms.h - M.dot(g)
    cbar = P.dot(r)
    cbar += g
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


def _complete_rows(terms: Terms, P: np.ndarray, passive: tuple[int, ...]) -> dict[str, np.ndarray]:
    """Ȧ, A⁺, Ṗ, M̄, c̄ and J̇ for any passive set, with every matrix formed."""
    M, C, v, Jx = terms.M, terms.C, terms.dq, terms.Jx
    n = M.shape[0]
    rows = list(passive)
    A = M[rows]
    Adot = (C + C.T)[rows]
    A_pinv = np.linalg.solve(A.dot(A.T), A).T  # Aᵀ(AAᵀ)⁻¹
    X = A_pinv.dot(Adot.dot(P))
    Pdot = -(X + X.T)
    PMP = P.dot(M).dot(P)
    Mbar = 0.5 * (PMP + PMP.T) + (np.eye(n) - P)
    g = A_pinv.dot(Adot.dot(v))  # A⁺ Ȧ v
    cbar = P.dot(C.dot(v)) + g - P.dot(M.dot(g))
    Jdot = terms.dJx.dot(P) + Jx.dot(Pdot)
    fields = {
        "Adot": Adot,
        "A_pinv": A_pinv,
        "Pdot": Pdot,
        "Mbar": Mbar,
        "cbar": cbar,
        "Jdot": Jdot,
    }
    for array in fields.values():
        array.setflags(write=False)
    return fields
