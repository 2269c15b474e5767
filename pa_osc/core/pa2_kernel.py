"""The PA² (N = 3) control step on Python floats: P, J, eq. 15 or eq. 20, and the QP data.

For the paper's arm and the rig's, every numpy call on a 3-vector or a 3×3 matrix costs
more than its arithmetic (docs/performance.md, "The bare step"). :class:`PA2Kernel`
reads the Pinocchio pass once with ``tolist()`` and computes the law's τ_osc (with
τ = Jᵀ f = P Jxᵀ f, P = I − a aᵀ/‖a‖², a = M's first row) and the torque QP's H and g
as floats, with the arithmetic of :mod:`pa_osc.core.laws` and
:class:`~pa_osc.core.qp.TorqueQP` written out; only τ_osc, H and g become arrays (P and
J are built as arrays only when a diagnostic asks for them).

It covers the laws' default forms: :class:`~pa_osc.core.laws.PDLaw` and
:class:`~pa_osc.core.laws.InverseDynamicsLaw` with ``momentum="measured"`` and no
secondary objective (at N = 3 their null-space term vanishes where Λ is not truncated).
:func:`pa2_kernel` returns None for anything else, and the kernel returns None at a
state it does not cover (Λ truncated, data too large or not finite): the controller
then takes its numpy path, which is the reference the tests hold this one to
(``tests/core/test_core_pa2_kernel.py``, 1e-12 at random states).
"""

from __future__ import annotations

import math

import numpy as np

from pa_osc.core.laws import InverseDynamicsLaw, Law, PDLaw
from pa_osc.core.qp import TorqueQP, TorqueQPProblem
from pa_osc.core.task_inverse import inverse_2x2

__all__ = ["PA2Kernel", "PA2Result", "pa2_kernel"]


PA2Result = tuple[TorqueQPProblem, float]
"""What the float step computed besides the Pinocchio pass: (the torque QP's problem,
with τ_osc [N·m] (3,), H (2, 2) — the kernel's work array, valid until its next call —
and g (2,) but no P, and p1 [kg·m²/s]). Its data is finite with gᵀg below the QP's
``scale_threshold``: solve it with ``checked=True``."""


def pa2_kernel(law: Law, qp: TorqueQP, n: int) -> PA2Kernel | None:
    """The float kernel for ``law`` and ``qp`` on an arm of ``n`` joints, or None.

    Chosen by capability, never by exact type: None unless n = 3 and the law says its
    step is one the kernel writes out (:attr:`Law.float_kernel
    <pa_osc.core.laws.Law.float_kernel>`: eq. 15 or eq. 20 in their default forms, with
    the class's own formulas). ``qp`` is the arm's torque QP for B = [0; I] (the
    controller passes it only for such a robot).
    """
    if n != 3 or qp.actuated.tolist() != [1, 2]:
        return None
    form = law.float_kernel
    if form == "pd" and isinstance(law, PDLaw):
        return PA2Kernel(law, qp)
    if form == "id" and isinstance(law, InverseDynamicsLaw):
        return PA2Kernel(law, qp)
    return None


class PA2Kernel:
    """τ_osc, H and g of one PA² step on floats (see the module docstring).

    Args:
        law: a :class:`PDLaw` or :class:`InverseDynamicsLaw` (see :func:`pa2_kernel`).
        qp: the controller's torque QP (its mode and r).
    """

    def __init__(self, law: PDLaw | InverseDynamicsLaw, qp: TorqueQP) -> None:
        self.inverse_dynamics = isinstance(law, InverseDynamicsLaw)
        self.gains = tuple(law.kp.ravel().tolist() + law.kd.ravel().tolist())
        self.sigma0_sq = law.sigma0**2 if isinstance(law, InverseDynamicsLaw) else 0.0
        paper = qp.settings.mode == "paper"
        # H = c P[1:, 1:] + d I and g = −c (P τ)[1:]: (c, d) = (2r, 1) paper, (1, 0) exact
        self.c = 2.0 * qp.settings.r if paper else 1.0
        self.d = 1.0 if paper else 0.0
        self.threshold = qp.scale_threshold
        self._H = np.empty((2, 2))
        self._problem = (qp.lower, qp.upper, qp.settings.mode, qp.actuated)
        self._make = TorqueQPProblem._make

    def __call__(
        self,
        M: np.ndarray,
        C: np.ndarray,
        Jx: np.ndarray,
        dJx: np.ndarray,
        Minv: np.ndarray | None,
        dq: np.ndarray,
        xx: float,
        xy: float,
        ref: tuple[float, float, float, float, float, float],
    ) -> PA2Result | None:
        """The step's QP problem (τ_osc, H, g) and p1, or None where the numpy path must answer.

        ``ref`` is the task's :meth:`~pa_osc.core.tasks.Task.reference_values`. With
        a = M's first row and s = 1/‖a‖², τ = Jᵀ f = P (Jxᵀ f) = t − a s (a·t) for
        t = Jxᵀ f; P τ = τ, so g = −c τ[1:], and H = c P[1:, 1:] + d I needs P's lower
        block only.
        """
        (a0, a1, a2), (_, m11, m12), (_, _, m22) = M.tolist()
        (j00, j01, j02), (j10, j11, j12) = Jx.tolist()
        d0, d1, d2 = dq.tolist()
        xdx, xdy, dxdx, dxdy, ax, ay = ref
        vx = j00 * d0 + j01 * d1 + j02 * d2  # ẋ = Jx q̇
        vy = j10 * d0 + j11 * d1 + j12 * d2
        ex, ey = xdx - xx, xdy - xy  # e = x_d − x
        kp00, kp01, kp10, kp11, kd00, kd01, kd10, kd11 = self.gains
        s = 1.0 / (a0 * a0 + a1 * a1 + a2 * a2)
        if self.inverse_dynamics:
            # eq. 20, the arithmetic of InverseDynamicsLaw._task_force: G = Jx N_c Jxᵀ
            # with N_c = M⁻¹ − e₁e₁ᵀ/M₁₁, the bias Jx M⁻¹ h − J̇x q̇ + Jx e₁ (Cᵀ q̇)₁/M₁₁
            if Minv is None:
                return None
            (c00, c01, c02), (c10, c11, c12), (c20, c21, c22) = C.tolist()
            (n00, n01, n02), (_, n11, n12), (_, _, n22) = Minv.tolist()
            h0 = c00 * d0 + c01 * d1 + c02 * d2  # h = C q̇
            h1 = c10 * d0 + c11 * d1 + c12 * d2
            h2 = c20 * d0 + c21 * d1 + c22 * d2
            k00 = j00 * n00 + j01 * n01 + j02 * n02  # Jx M⁻¹ (M⁻¹ symmetric)
            k01 = j00 * n01 + j01 * n11 + j02 * n12
            k02 = j00 * n02 + j01 * n12 + j02 * n22
            k10 = j10 * n00 + j11 * n01 + j12 * n02
            k11 = j10 * n01 + j11 * n11 + j12 * n12
            k12 = j10 * n02 + j11 * n12 + j12 * n22
            inv_m11 = 1.0 / a0
            g00 = k00 * j00 + k01 * j01 + k02 * j02 - j00 * j00 * inv_m11
            g01 = k00 * j10 + k01 * j11 + k02 * j12 - j00 * j10 * inv_m11
            g10 = k10 * j00 + k11 * j01 + k12 * j02 - j10 * j00 * inv_m11
            g11 = k10 * j10 + k11 * j11 + k12 * j12 - j10 * j10 * inv_m11
            if self.sigma0_sq > 0.0:
                # truncated where μ₂(G) < μ₀ = σ₀²/tr(PM), tr(PM) = tr(M) − aᵀMa s: the
                # numpy path's robust inverse answers there
                mu1 = 0.5 * (g00 + g11) + math.hypot(0.5 * (g00 - g11), 0.5 * (g01 + g10))
                ma1 = a0 * a1 + m11 * a1 + m12 * a2  # M a; (M a)₀ = a·a
                ma2 = a0 * a2 + m12 * a1 + m22 * a2
                trace = a0 + m11 + m22 - (a0 / s + a1 * ma1 + a2 * ma2) * s
                det = g00 * g11 - g01 * g10
                if not (det > 0.0 and det >= self.sigma0_sq / trace * mu1):
                    return None  # (det = 0 only where J = 0: the matrix path's pseudo-inverse)
                # μ₂ ≥ μ₀ > 0: G is safely invertible, the plain 2×2 inverse
                l00, l01, l10, l11 = g11 / det, -g01 / det, -g10 / det, g00 / det
            else:  # σ₀ = 0: the paper's inverse, the pseudo-inverse where G is singular
                l00, l01, l10, l11 = inverse_2x2(g00, g01, g10, g11)
            k = (c00 * d0 + c10 * d1 + c20 * d2) * inv_m11  # (Ȧ q̇ − h₁)/M₁₁ = (Cᵀq̇)₁/M₁₁
            (e00, e01, e02), (e10, e11, e12) = dJx.tolist()
            bx = k00 * h0 + k01 * h1 + k02 * h2 - (e00 * d0 + e01 * d1 + e02 * d2) + j00 * k
            by = k10 * h0 + k11 * h1 + k12 * h2 - (e10 * d0 + e11 * d1 + e12 * d2) + j10 * k
            dex, dey = dxdx - vx, dxdy - vy  # ė = ẋ_d − Jx q̇
            fx = ax + kd00 * dex + kd01 * dey + kp00 * ex + kp01 * ey + bx
            fy = ay + kd10 * dex + kd11 * dey + kp10 * ex + kp11 * ey + by
            fx, fy = l00 * fx + l01 * fy, l10 * fx + l11 * fy  # Λ (…)
        else:  # eq. 15: Kp e − Kd Jx q̇
            fx = kp00 * ex + kp01 * ey - (kd00 * vx + kd01 * vy)
            fy = kp10 * ex + kp11 * ey - (kd10 * vx + kd11 * vy)
        t0 = j00 * fx + j10 * fy  # Jxᵀ f
        t1 = j01 * fx + j11 * fy
        t2 = j02 * fx + j12 * fy
        along = (a0 * t0 + a1 * t1 + a2 * t2) * s
        t0, t1, t2 = t0 - a0 * along, t1 - a1 * along, t2 - a2 * along  # τ = P Jxᵀ f
        c = self.c
        g1, g2 = -c * t1, -c * t2
        if not g1 * g1 + g2 * g2 <= self.threshold:
            return None  # far outside the box, or not finite: the QP's scaling and checks
        H = self._H  # c P[1:, 1:] + d I, in place (ProxQP copies it)
        H[0, 0] = c * (1.0 - a1 * a1 * s) + self.d
        H[0, 1] = H[1, 0] = -c * a1 * a2 * s
        H[1, 1] = c * (1.0 - a2 * a2 * s) + self.d
        lower, upper, mode, actuated = self._problem
        tau = np.array((t0, t1, t2))
        problem = self._make((H, np.array((g1, g2)), lower, upper, tau, None, mode, actuated))
        return problem, a0 * d0 + a1 * d1 + a2 * d2
