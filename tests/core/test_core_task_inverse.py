"""pa_osc.core.task_inverse: exact above the threshold, continuous and bounded below it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pa_osc import Robot, project
from pa_osc.core.task_inverse import eigenvalue_threshold, robust_inverse


def _matrix(entries: tuple[float, float, float, bool]) -> np.ndarray:
    l00, l01, l11, _ = entries
    return np.array([[l00, l01], [l01, l11]])


def _gram(rng: np.random.Generator, mu1: float, mu2: float) -> np.ndarray:
    angle = rng.uniform(0, math.pi)
    v = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    return v @ np.diag([mu1, mu2]) @ v.T


@pytest.mark.parametrize("seed", range(20))
def test_identical_to_the_inverse_above_the_threshold(seed: int) -> None:
    rng = np.random.default_rng(seed)
    mu2 = 10 ** rng.uniform(-3, 1)
    G = _gram(rng, mu2 * 10 ** rng.uniform(0, 4), mu2)
    result = robust_inverse(G[0, 0], G[0, 1], G[1, 1], mu0=mu2 * 0.999)
    assert result[3] is False
    expected = np.linalg.inv(G)
    np.testing.assert_allclose(_matrix(result), expected, rtol=1e-12, atol=0)


@pytest.mark.parametrize("seed", range(20))
def test_bounded_by_two_over_mu0_for_every_psd_matrix(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    mu0 = 10 ** rng.uniform(-8, -2)
    for mu2 in (0.0, 1e-300, mu0 * 1e-6, mu0 * 0.5, mu0 * 0.999):
        G = _gram(rng, 10 ** rng.uniform(-2, 2), mu2)
        Lambda = _matrix(robust_inverse(G[0, 0], G[0, 1], G[1, 1], mu0))
        assert np.all(np.isfinite(Lambda))
        assert np.linalg.norm(Lambda, 2) <= 2.0 / mu0 * (1 + 1e-12)
        np.testing.assert_allclose(Lambda, Lambda.T)
        assert np.min(np.linalg.eigvalsh(Lambda)) > 0  # still positive definite


def test_continuous_through_the_threshold() -> None:
    rng = np.random.default_rng(5)
    mu0 = 1e-4
    angle_basis = _gram(rng, 1.0, 0.0)  # fixes the eigenvectors; only μ₂ moves
    v2 = np.linalg.eigh(angle_basis)[1][:, 0]
    v1 = np.linalg.eigh(angle_basis)[1][:, 1]
    previous = None
    for mu2 in np.linspace(0.5 * mu0, 1.5 * mu0, 2001):
        G = 2.0 * np.outer(v1, v1) + mu2 * np.outer(v2, v2)
        Lambda = _matrix(robust_inverse(G[0, 0], G[0, 1], G[1, 1], mu0))
        if previous is not None:
            # Lipschitz with constant 1/μ₀² along μ₂ (|f′| ≤ 1/μ₀² here): no jump
            assert np.abs(Lambda - previous).max() <= (1.0 / mu0**2) * (mu0 / 2000) * 1.01
        previous = Lambda


def test_sigma_threshold_guarantees_the_eigenvalue_threshold() -> None:
    # σ_min(J) ≥ σ₀ ⇒ μ₂(J M̄⁻¹ Jᵀ) ≥ μ₀ = σ₀² / tr(PMP), at random states of random arms
    rng = np.random.default_rng(11)
    for n in (3, 4, 6):
        robot = Robot.uniform(n, mass=float(rng.uniform(0.5, 2)))
        for _ in range(20):
            q = rng.uniform(-np.pi, np.pi, n)
            terms = robot.terms(q, np.zeros(n), inverse_inertia=True)
            state = project(terms)
            sigma = state.sigma_min()
            Nc = terms.Minv - np.outer(np.eye(n)[0], np.eye(n)[0]) / terms.M[0, 0]
            G = terms.Jx @ Nc @ terms.Jx.T
            mu2 = np.linalg.eigvalsh(G)[0]
            assert mu2 >= eigenvalue_threshold(sigma, terms.M) * (1 - 1e-10)


def test_zero_threshold_is_the_plain_inverse() -> None:
    G = np.array([[2.0, 0.5], [0.5, 1.0]])
    assert eigenvalue_threshold(0.0, np.eye(3)) == 0.0
    np.testing.assert_allclose(_matrix(robust_inverse(2.0, 0.5, 1.0, 0.0)), np.linalg.inv(G))
