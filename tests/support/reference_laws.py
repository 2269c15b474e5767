"""Reference formulas the library's kernels are held to (test support, not the library).

:func:`formed_projection` is the projection of docs/mathematics.md, "Cyclic passive
coordinates", with every matrix formed for any passive set S (A = S M, A⁺ = Aᵀ(AAᵀ)⁻¹,
P = I − A⁺A, ...), written independently of :func:`pa_osc.core.projection.project`.
"""

from __future__ import annotations

from collections.abc import Sequence
from types import SimpleNamespace

import numpy as np

from pa_osc.core.model import Terms


def formed_projection(terms: Terms, passive: Sequence[int]) -> SimpleNamespace:
    """A, Ȧ, A⁺, P, Ṗ, M̄, c̄, J, J̇, N_c and the momenta A v at ``terms``, all formed."""
    rows = [int(i) for i in passive]
    M, C, v, Jx = np.asarray(terms.M), np.asarray(terms.C), terms.dq, terms.Jx
    n = M.shape[0]
    A = M[rows]
    Adot = (C + C.T)[rows]
    A_pinv = A.T @ np.linalg.inv(A @ A.T)
    P = np.eye(n) - A_pinv @ A
    X = A_pinv @ Adot @ P
    Pdot = -(X + X.T)
    Mbar = P @ M @ P + np.eye(n) - P
    g = A_pinv @ Adot @ v
    cbar = P @ (C @ v) + g - P @ M @ g
    Minv = np.linalg.inv(M)
    S = np.eye(n)[rows]
    Nc = Minv - S.T @ np.linalg.inv(S @ M @ S.T) @ S
    return SimpleNamespace(
        A=A,
        Adot=Adot,
        A_pinv=A_pinv,
        P=P,
        Pdot=Pdot,
        Mbar=Mbar,
        cbar=cbar,
        J=Jx @ P,
        Jdot=terms.dJx @ P + Jx @ Pdot,
        Minv=Minv,
        Nc=Nc,
        momentum=A @ v,
    )
