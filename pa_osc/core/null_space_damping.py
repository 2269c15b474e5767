"""Null-space damping that dissipates the self-motion of the constrained dynamics.

With the inverse-dynamics law realized exactly, the constrained closed loop is

    q̈ = J̄ a_x + N q̈0,    J̄ = M̄⁻¹ Jᵀ Λ,  N = I − J̄ J,  a_x = ẍ_cmd − J̇ q̇

(eq. 20 with τ0 = M̄ q̈0 + c̄; J N = 0, N J̄ = 0). The self-motion is v = N q̇ and its
kinetic energy, in the M̄ metric, is the arm's kinetic energy less the task's:

    E_n = ½ vᵀ M̄ v = ½ q̇ᵀ B q̇,    B = M̄ − Jᵀ Λ J = M̄ N    (symmetric, B J̄ = 0).

Along the closed loop, B q̈ = M̄ N q̈0, so

    Ė_n = vᵀ M̄ q̈0 + ½ q̇ᵀ Ḃ q̇,   ½ q̇ᵀ Ḃ q̇ = vᵀ Ḃ (q̇ − ½ v)

(J̄ᵀ Ḃ J̄ = 0 since B J̄ = 0). The second term is how the task motion feeds the
self-motion: the null space turns as the arm moves, at a rate that grows with |q̇|.
Plain damping q̈0 = −k_n q̇ gives vᵀ M̄ q̈0 = −2 k_n E_n, which loses to that term once
|q̇| is large (a random N = 7 arm spun up to 3e3 rad/s with k_n = 20 /s). The
acceleration of :func:`dissipative_damping`,

    q̈0 = −k_n q̇ − M̄⁻¹ Ḃ (q̇ − ½ v),

cancels it: Ė_n = −2 k_n E_n exactly, whatever the task does. Hence
E_n(t) = E_n(0) e^{−2 k_n t}: from rest the arm never moves in its self-motion, and its
kinetic energy is the task's, ½ ẋᵀ Λ ẋ. It needs the exact Λ (J J̄ = I): where the robust
inverse truncates Λ the law falls back to the plain damping.

Ḃ w is formed from the step's arrays (M, C with Ṁ = C + Cᵀ, P, Jx, J̇x, M⁻¹) without
forming M̄⁻¹: on the range of P, M̄⁻¹ = N_c = M⁻¹ − e₁e₁ᵀ/M₁₁, and M̄ is the identity
on the span of Aᵀ (docs/mathematics.md, "Null-space damping").
"""

from __future__ import annotations

import numpy as np

from pa_osc.core.step_work import StepArrays

__all__ = ["dissipative_damping", "self_motion_energy"]


def _mbar_inv(arrays: StepArrays, Minv: np.ndarray, y: np.ndarray) -> np.ndarray:
    """M̄⁻¹ y = N_c P y + (I − P) y with N_c = M⁻¹ − e₁e₁ᵀ/M₁₁ (y a vector or N×k)."""
    Py = arrays.P.dot(y)
    out = Minv.dot(Py)
    out[0] -= Py[0] / arrays.M[0, 0]
    out += y
    out -= Py
    return out


def dissipative_damping(
    arrays: StepArrays,
    Lambda: tuple[float, float, float, float],
    damping: float,
) -> np.ndarray:
    """q̈0 = −k_n q̇ − M̄⁻¹ Ḃ (q̇ − ½ v), v = N q̇: the self-motion's energy decays at 2 k_n.

    Args:
        arrays: the step's arrays (M⁻¹ included or computed here).
        Lambda: the law's exact Λ = (J M̄⁻¹ Jᵀ)⁻¹, as (l00, l01, l10, l11).
        damping: k_n [1/s].

    Returns:
        q̈0 [rad/s²], (N,), for τ0 = M̄ q̈0 + c̄.
    """
    M, C, P, Jx, dJx, dq = arrays.M, arrays.C, arrays.P, arrays.Jx, arrays.dJx, arrays.dq
    Minv = arrays.Minv if arrays.Minv is not None else arrays.terms().Minv
    J = arrays.J
    L = np.array(Lambda, dtype=float).reshape(2, 2)
    Mdot = C + C.T
    a, adot = M[0], Mdot[0]
    a_sq = float(a.dot(a))
    # Ṗ = −A⁺ Ȧ P − P Ȧᵀ A⁺ᵀ (A⁺ = a/‖a‖²)
    X = np.outer(a / a_sq, adot.dot(P))
    Pdot = -(X + X.T)
    dJ = dJx.dot(P) + Jx.dot(Pdot)
    MP = M.dot(P)
    # d/dt M̄ = Ṗ M P + P Ṁ P + P M Ṗ − Ṗ
    dMbar = Pdot.dot(MP) + P.dot(Mdot).dot(P) + MP.T.dot(Pdot) - Pdot
    W = _mbar_inv(arrays, Minv, J.T)  # M̄⁻¹ Jᵀ, (N, 2)
    # Ġ = J̇ M̄⁻¹ Jᵀ + J M̄⁻¹ J̇ᵀ − (M̄⁻¹ Jᵀ)ᵀ (d/dt M̄) (M̄⁻¹ Jᵀ);  Λ̇ = −Λ Ġ Λ
    dG = dJ.dot(W)
    dG = dG + dG.T - W.T.dot(dMbar).dot(W)
    dL = -L.dot(dG).dot(L)
    v = dq - W.dot(L.dot(J.dot(dq)))  # N q̇ = q̇ − J̄ J q̇
    w = dq - 0.5 * v
    # Ḃ w = (d/dt M̄) w − J̇ᵀ Λ J w − Jᵀ Λ̇ J w − Jᵀ Λ J̇ w
    Jw, dJw = J.dot(w), dJ.dot(w)
    Bdot_w = dMbar.dot(w) - dJ.T.dot(L.dot(Jw)) - J.T.dot(dL.dot(Jw) + L.dot(dJw))
    return -damping * dq - _mbar_inv(arrays, Minv, Bdot_w)


def self_motion_energy(arrays: StepArrays, Lambda: np.ndarray | None = None) -> float:
    """E_n = ½ q̇ᵀ (M̄ − Jᵀ Λ J) q̇ [J]: the kinetic energy of the self-motion (exact Λ)."""
    Minv = arrays.Minv if arrays.Minv is not None else arrays.terms().Minv
    J, dq = arrays.J, arrays.dq
    W = _mbar_inv(arrays, Minv, J.T)
    L = np.linalg.inv(J.dot(W)) if Lambda is None else Lambda
    P, M = arrays.P, arrays.M
    Pq = P.dot(dq)
    mbar_dq = P.dot(M.dot(Pq)) + dq - Pq
    Jdq = J.dot(dq)
    return float(0.5 * (dq.dot(mbar_dq) - Jdq.dot(L.dot(Jdq))))
