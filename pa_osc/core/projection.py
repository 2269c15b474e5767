"""The projection layer: constrained dynamics of the momentum constraint A(q) q̇ = p1.

p1 is conserved (the first joint is passive); the formulas hold for every p1, the
paper's p1 = 0 included. See docs/mathematics.md, "Projection" and "Non-zero momentum".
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
    """Smallest singular value of a 2×N Jacobian: → 0 at a constrained singularity.

    σ_min² is the smaller eigenvalue of the 2×2 G = J Jᵀ, in closed form:
    λ_min = det G / λ_max (no cancellation; accurate to round-off while
    σ_min ≳ 1e-8 σ_max, far below any singularity threshold).
    """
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
        terms: the terms this was computed from.
        P: null-space projector I − A⁺A (symmetric, idempotent, rank N−1), (N, N).
        J: task Jacobian Jx P in [m/rad], (2, N).
        p1: momentum conjugate to q1, A q̇, in [kg·m²/s].
    """

    terms: Terms
    P: np.ndarray
    J: np.ndarray
    p1: float

    @functools.cached_property
    def A(self) -> np.ndarray:
        """Constraint row, the first row of M, (1, N) (a copy)."""
        return _frozen(self.terms.M[0:1].copy())

    @functools.cached_property
    def _dynamics(self) -> dict[str, np.ndarray]:
        # I − P = u uᵀ as projector() forms it (the same bits as when P was formed)
        return _complete(self.terms, self.P, projector(self.terms.M)[1])

    @functools.cached_property
    def Adot(self) -> np.ndarray:
        """Time derivative of A, the first row of Ṁ, (1, N)."""
        return self._dynamics["Adot"]

    @functools.cached_property
    def A_pinv(self) -> np.ndarray:
        """Moore–Penrose inverse Aᵀ / (A Aᵀ), (N, 1)."""
        return self._dynamics["A_pinv"]

    @functools.cached_property
    def Pdot(self) -> np.ndarray:
        """Time derivative of P, −A⁺ȦP − PȦᵀA⁺ᵀ, (N, N)."""
        return self._dynamics["Pdot"]

    @functools.cached_property
    def Mbar(self) -> np.ndarray:
        """Constrained inertia P M P + I − P (symmetric positive definite), (N, N)."""
        return self._dynamics["Mbar"]

    @functools.cached_property
    def cbar(self) -> np.ndarray:
        """C̄ q̇ = P h + (I − P M) A⁺ Ȧ q̇ in [N·m], (N,), valid for every p1.

        At p1 = 0 it equals the paper's P h + P M Ṗ q̇ + A⁺ Ȧ q̇ (docs/mathematics.md,
        "Non-zero momentum").
        """
        return self._dynamics["cbar"]

    def bias_at(self, velocity: np.ndarray) -> np.ndarray:
        """c̄ for a law that assumes the joint velocity ``velocity`` [rad/s] in Ȧ q̇.

        P h + (I − P M) A⁺ Ȧ v in [N·m], (N,), with h and Ȧ of the measured state;
        ``bias_at(terms.dq)`` is :attr:`cbar`. A new array.
        """
        M, a = self.terms.M, self.terms.M[0]
        g = a * (float(self.terms.Mdot[0].dot(velocity)) / float(a.dot(a)))  # A⁺ Ȧ v
        return self.P.dot(self.terms.h - M.dot(g)) + g

    @functools.cached_property
    def Jdot(self) -> np.ndarray:
        """Time derivative of J, J̇x P + Jx Ṗ, (2, N)."""
        return self._dynamics["Jdot"]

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
    """Project the dynamics in ``terms`` onto the null space of A (paper §II-B, corrected).

    See docs/mathematics.md, "Projection". P, J and p1 are computed here, the rest on
    first access (see :class:`ProjectedState`).
    """
    M = terms.M
    P = projector(M)[0]
    J = terms.Jx.dot(P)
    P.setflags(write=False)
    J.setflags(write=False)
    return ProjectedState(terms, P, J, float(M[0].dot(terms.dq)))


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
