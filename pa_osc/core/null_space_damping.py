"""Null-space damping that dissipates the self-motion of the constrained dynamics.

With the inverse-dynamics law realized exactly, the constrained closed loop is

    q̈ = J̄ a_x + N q̈0,    J̄ = M̄⁻¹ Jᵀ Λ,  N = I − J̄ J,  a_x = ẍ_cmd − J̇ q̇

(eq. 20 with τ0 = M̄ q̈0 + c̄; J N = 0, N J̄ = 0). The self-motion is v = N q̇ and its
kinetic energy, in the M̄ metric, is the arm's kinetic energy less the task's:

    E_n = ½ vᵀ M̄ v = ½ q̇ᵀ B q̇,    B = M̄ − Jᵀ Λ J = M̄ N    (symmetric, B J̄ = 0).

Along the closed loop, B q̈ = M̄ N q̈0, so

    Ė_n = vᵀ M̄ q̈0 + ½ q̇ᵀ Ḃ q̇,   ½ q̇ᵀ Ḃ q̇ = vᵀ Ḃ (q̇ − ½ v)

(J̄ᵀ Ḃ J̄ = 0 since B J̄ = 0). The second term is how the task motion feeds the
self-motion: the null space turns as the arm moves, at a rate that grows with ‖q̇‖.
Plain damping q̈0 = −k_n q̇ gives vᵀ M̄ q̈0 = −2 k_n E_n, which loses to that term once
‖q̇‖ is large (a random N = 7 arm spun up to 3e3 rad/s with k_n = 20 /s). The
acceleration of :func:`dissipative_damping`,

    q̈0 = −k_n q̇ − M̄⁻¹ Ḃ (q̇ − ½ v),

cancels it: Ė_n = −2 k_n E_n exactly, whatever the task does. Hence
E_n(t) = E_n(0) e^{−2 k_n t}: from rest the arm never moves in its self-motion, and its
kinetic energy is the task's, ½ ẋᵀ Λ ẋ. It needs the exact Λ (J J̄ = I): where the robust
inverse truncates Λ the law falls back to the plain damping. It also needs the torques
realized: near singularities it asks for far more than the plain damping, the motors
saturate and the premise is gone, so it is an option
(``InverseDynamicsLaw(null_space_form="dissipative")``), not the default.

Ḃ w is formed from the step's arrays (M, C with Ṁ = C + Cᵀ, Jx, J̇x, M⁻¹) by
matrix-vector products, without forming M̄⁻¹, Ṗ or J̇: on the range of P,
M̄⁻¹ = N_c = M⁻¹ − e₁e₁ᵀ/M₁₁, M̄ is the identity on the span of Aᵀ, and Ṗ has rank 2
(docs/mathematics.md, "Null-space damping").
"""

from __future__ import annotations

import numpy as np

from pa_osc.core.projection import ProjectedState
from pa_osc.core.step_work import StepArrays

__all__ = ["dissipative_damping", "formed_dissipative_damping", "self_motion_energy"]


class _Operators:
    """P, Ṗ, Ṁ, M̄⁻¹ and d/dt M̄ applied to a vector or an N×k block, each O(N²) or less.

    With a = Aᵀ (M's first row), u = a/‖a‖² and b = P ȧ (ȧ = Ṁ's first row):
    P y = y − u (a·y), Ṗ y = −(u (b·y) + b (u·y)) (the rank-2 Ṗ = −A⁺ȦP − PȦᵀA⁺ᵀ),
    Ṁ y = C y + Cᵀ y, M̄⁻¹ y = N_c P y + (I − P) y with N_c = M⁻¹ − e₁e₁ᵀ/M₁₁.
    """

    def __init__(self, arrays: StepArrays, Minv: np.ndarray) -> None:
        self.M, self.C, self.Minv = arrays.M, arrays.C, Minv
        a = arrays.M[0]
        self.a = a
        self.u = a / float(a.dot(a))
        adot = arrays.C[0] + arrays.C[:, 0]  # Ṁ's first row (Ṁ = C + Cᵀ)
        self.b = self.P(adot)

    def P(self, y: np.ndarray) -> np.ndarray:
        return y - np.multiply.outer(self.u, self.a.dot(y))

    def Pdot(self, y: np.ndarray) -> np.ndarray:
        return -(
            np.multiply.outer(self.u, self.b.dot(y)) + np.multiply.outer(self.b, self.u.dot(y))
        )

    def Mdot(self, y: np.ndarray) -> np.ndarray:
        return self.C.dot(y) + self.C.T.dot(y)

    def Mbar_inv(self, y: np.ndarray) -> np.ndarray:
        Py = self.P(y)
        out = self.Minv.dot(Py)
        out[0] -= Py[0] / self.M[0, 0]
        return out + (y - Py)

    def Mbar_dot(self, y: np.ndarray) -> np.ndarray:
        """(d/dt M̄) y = Ṗ M P y + P Ṁ P y + P M Ṗ y − Ṗ y."""
        Py, Pdy = self.P(y), self.Pdot(y)
        return self.Pdot(self.M.dot(Py)) + self.P(self.Mdot(Py) + self.M.dot(Pdy)) - Pdy


def dissipative_damping(
    arrays: StepArrays,
    Lambda: tuple[float, float, float, float],
    damping: float,
) -> np.ndarray:
    """q̈0 = −k_n q̇ − M̄⁻¹ Ḃ (q̇ − ½ v), v = N q̇: the self-motion's energy decays at 2 k_n.

    Matrix-vector products only (O(N²)): J y = Jx P y, J̇ y = J̇x P y + Jx Ṗ y, and
    Ḃ w = (d/dt M̄) w − J̇ᵀ Λ J w − Jᵀ Λ̇ J w − Jᵀ Λ J̇ w with Λ̇ = −Λ Ġ Λ,
    Ġ = J̇ W + (J̇ W)ᵀ − Wᵀ (d/dt M̄) W, W = M̄⁻¹ Jᵀ.

    Args:
        arrays: the step's arrays (M⁻¹ included or computed here).
        Lambda: the law's exact Λ = (J M̄⁻¹ Jᵀ)⁻¹, as (l00, l01, l10, l11).
        damping: k_n [1/s].

    Returns:
        q̈0 [rad/s²], (N,), for τ0 = M̄ q̈0 + c̄.
    """
    Minv = arrays.Minv if arrays.Minv is not None else arrays.terms().Minv
    op = _Operators(arrays, Minv)
    Jx, dJx, dq = arrays.Jx, arrays.dJx, arrays.dq
    L = np.array(Lambda, dtype=float).reshape(2, 2)

    def J(y: np.ndarray) -> np.ndarray:
        return Jx.dot(op.P(y))

    def J_dot(y: np.ndarray) -> np.ndarray:
        return dJx.dot(op.P(y)) + Jx.dot(op.Pdot(y))

    def J_T(z: np.ndarray) -> np.ndarray:
        return op.P(Jx.T.dot(z))

    def J_dot_T(z: np.ndarray) -> np.ndarray:
        return op.P(dJx.T.dot(z)) + op.Pdot(Jx.T.dot(z))

    W = op.Mbar_inv(arrays.J.T.copy())  # M̄⁻¹ Jᵀ, (N, 2)
    dJW = J_dot(W)
    dG = dJW + dJW.T - W.T.dot(op.Mbar_dot(W))
    dL = -L.dot(dG).dot(L)
    v = dq - W.dot(L.dot(J(dq)))  # N q̇ = q̇ − J̄ J q̇
    w = dq - 0.5 * v
    Jw = J(w)
    Bdot_w = op.Mbar_dot(w) - J_dot_T(L.dot(Jw)) - J_T(dL.dot(Jw) + L.dot(J_dot(w)))
    return -damping * dq - op.Mbar_inv(Bdot_w)


def formed_dissipative_damping(
    state: ProjectedState, Lambda: np.ndarray, damping: float
) -> np.ndarray:
    """The q̈0 of :func:`dissipative_damping` for any passive set, from formed matrices.

    The same law, q̈0 = −k_n q̇ − M̄⁻¹ Ḃ (q̇ − ½ v), v = N q̇, with M̄⁻¹ = N_c + (I − P)
    and d/dt M̄ = Ṗ M P + P Ṁ P + P M Ṗ − Ṗ; J = Jx P, J̇ the state's.

    Args:
        state: the projected state (any k).
        Lambda: the exact Λ = (Jx N_c Jxᵀ)⁻¹, (d, d).
        damping: k_n [1/s].

    Returns:
        q̈0 [rad/s²], (nv,), for τ0 = M̄ q̈0 + c̄.
    """
    terms = state.terms
    P, Pdot, Nc = state.P, state.Pdot, state.Nc
    M, dq = terms.M, terms.dq
    J, Jdot = state.J, state.Jdot

    def mbar_inv(y: np.ndarray) -> np.ndarray:
        return Nc.dot(y) + y - P.dot(y)

    Mbar_dot = Pdot.dot(M).dot(P) + P.dot(terms.Mdot).dot(P) + P.dot(M).dot(Pdot) - Pdot
    W = mbar_inv(J.T)  # M̄⁻¹ Jᵀ, (nv, d)
    dJW = Jdot.dot(W)
    dL = -Lambda.dot(dJW + dJW.T - W.T.dot(Mbar_dot).dot(W)).dot(Lambda)
    v = dq - W.dot(Lambda.dot(J.dot(dq)))  # N q̇
    w = dq - 0.5 * v
    Jw = J.dot(w)
    Bdot_w = (
        Mbar_dot.dot(w) - Jdot.T.dot(Lambda.dot(Jw)) - J.T.dot(dL.dot(Jw) + Lambda.dot(Jdot.dot(w)))
    )
    return -damping * dq - mbar_inv(Bdot_w)


def self_motion_energy(arrays: StepArrays, Lambda: np.ndarray | None = None) -> float:
    """E_n = ½ q̇ᵀ (M̄ − Jᵀ Λ J) q̇ [J]: the kinetic energy of the self-motion (exact Λ;
    None: Λ = (J M̄⁻¹ Jᵀ)⁻¹ formed here)."""
    Minv = arrays.Minv if arrays.Minv is not None else arrays.terms().Minv
    op = _Operators(arrays, Minv)
    J, dq = arrays.J, arrays.dq
    L = np.linalg.inv(J.dot(op.Mbar_inv(J.T.copy()))) if Lambda is None else Lambda
    Pq = op.P(dq)
    mbar_dq = op.P(arrays.M.dot(Pq)) + dq - Pq
    Jdq = J.dot(dq)
    return float(0.5 * (dq.dot(mbar_dq) - Jdq.dot(L.dot(Jdq))))
