"""A singularity-robust inverse of the task-space mobility G = J M̄⁻¹ Jᵀ (2×2 closed form, d×d).

Eq. 20 needs Λ = G⁻¹. Near a constrained singularity (σ_min(J) → 0) the smaller
eigenvalue μ₂ of G goes to zero like σ_min² and Λ explodes. :func:`robust_inverse`
replaces 1/μ on each eigen-direction by

    f(μ) = 1/μ                     for μ ≥ μ₀
    f(μ) = (2 μ₀ − μ) / μ₀²         for 0 ≤ μ < μ₀   (f(μ₀) = 1/μ₀, f′(μ₀) = −1/μ₀²)

which is continuous and once differentiable at μ₀ and bounded by 2/μ₀, so ‖Λ‖ ≤ 2/μ₀
always and Λ = G⁻¹ exactly (the plain 2×2 inverse, to round-off) whenever μ₂ ≥ μ₀.

The threshold is stated on σ_min(J) (the quantity the diagnostics report): with σ₀
given, :func:`eigenvalue_threshold` returns μ₀ = σ₀² / tr(P M P). Since
μ₂ ≥ σ_min(J)² / λ_max(P M P) and λ_max ≤ tr, every state with σ_min(J) ≥ σ₀ has
μ₂ ≥ μ₀: eq. 20 is untouched there (docs/mathematics.md, "Singular passages").
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["eigenvalue_threshold", "inverse_2x2", "robust_inverse", "robust_inverse_sym"]


def eigenvalue_threshold(sigma0: float, M: np.ndarray) -> float:
    """μ₀ = σ₀² / tr(P M P) for the arm with inertia ``M`` [kg·m²].

    tr(P M P) = tr(M) − aᵀ M a / ‖a‖², with a = A = the first row of M (P = I − aaᵀ/‖a‖²).

    Args:
        sigma0: threshold on σ_min(J) in [m/rad]; 0 disables the robust inverse.
        M: inertia matrix, (N, N).
    """
    if sigma0 <= 0.0:
        return 0.0
    a = M[0]
    trace = float(np.trace(M)) - float(a.dot(M.dot(a))) / float(a.dot(a))
    return sigma0 * sigma0 / trace


def robust_inverse(
    g00: float, g01: float, g11: float, mu0: float
) -> tuple[float, float, float, bool]:
    """Λ = f(G) for the symmetric 2×2 G = [[g00, g01], [g01, g11]].

    Args:
        g00, g01, g11: the entries of G (symmetric positive semi-definite).
        mu0: the eigenvalue threshold μ₀ (see :func:`eigenvalue_threshold`); 0 gives
            the plain inverse (the pseudo-inverse's behaviour is not attempted: a
            singular G with μ₀ = 0 returns infinities).

    Returns:
        (λ00, λ01, λ11, truncated): Λ's entries and whether μ₂ < μ₀ changed them.
    """
    half_diff = 0.5 * (g00 - g11)
    radius = math.hypot(half_diff, g01)
    mu1 = 0.5 * (g00 + g11) + radius
    det = g00 * g11 - g01 * g01
    mu2 = det / mu1 if mu1 > 0.0 else 0.0  # no cancellation, unlike mean − radius
    if mu2 >= mu0 and det > 0.0:
        return g11 / det, -g01 / det, g00 / det, False
    f1 = _f(mu1, mu0)
    f2 = _f(mu2, mu0)
    if radius == 0.0:  # G = μ I: every direction is an eigen-direction
        return f1, 0.0, f1, True
    # eigenvector of μ₁: (cos θ, sin θ) with tan 2θ = 2 g01 / (g00 − g11)
    theta = 0.5 * math.atan2(g01, half_diff)
    c, s = math.cos(theta), math.sin(theta)
    return (
        f1 * c * c + f2 * s * s,
        (f1 - f2) * c * s,
        f1 * s * s + f2 * c * c,
        True,
    )


def _f(mu: float, mu0: float) -> float:
    if mu >= mu0:
        return 1.0 / mu
    return (2.0 * mu0 - max(mu, 0.0)) / (mu0 * mu0)


def inverse_2x2(a: float, b: float, c: float, d: float) -> tuple[float, float, float, float]:
    """Inverse of [[a, b], [c, d]] as four floats; the pseudo-inverse when it is singular."""
    det = a * d - b * c
    scale = max(abs(a), abs(d), 1e-300)
    if abs(det) < 1e-12 * scale * scale:
        (a, b), (c, d) = np.linalg.pinv(np.array([[a, b], [c, d]]), rcond=1e-10).tolist()
        return a, b, c, d
    return d / det, -b / det, -c / det, a / det


def _truncated_reciprocal(mu: float, mu0: float) -> float:
    """f(μ) of this module: 1/μ at and above μ₀, (2μ₀ − μ)/μ₀² below."""
    if mu >= mu0:
        return 1.0 / mu
    return (2.0 * mu0 - max(mu, 0.0)) / (mu0 * mu0)


def robust_inverse_sym(G: np.ndarray, mu0: float) -> tuple[np.ndarray, bool]:
    """Λ = f(G) for a symmetric PSD d×d G, f as in :func:`robust_inverse`.

    f(μ) = 1/μ for μ ≥ μ₀ and (2μ₀ − μ)/μ₀² below, on each eigen-direction; G⁻¹
    itself when every eigenvalue is ≥ μ₀ (then by a Cholesky solve).

    Returns:
        (Λ, truncated).
    """
    G = 0.5 * (G + G.T)
    mu, vectors = np.linalg.eigh(G)
    if mu[0] >= mu0 and mu[0] > 0.0:
        return np.linalg.inv(G), False
    f = np.array([_truncated_reciprocal(float(m), mu0) for m in mu])
    return (vectors * f).dot(vectors.T), True
