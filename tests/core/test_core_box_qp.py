"""pa_osc.core.qp.polish.solve_box_qp: the exact box solver against enumeration of active sets."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pa_osc.core.qp.polish import kkt_violation, solve_box_qp


def _random_problem(rng: np.random.Generator, n: int, g_scale: float = 10.0):
    root = rng.normal(size=(n, n))
    H = root @ root.T + 0.05 * np.eye(n)
    g = g_scale * rng.normal(size=n)
    upper = rng.uniform(0.1, 5.0, n)
    lower = -rng.uniform(0.1, 5.0, n)
    return H, g, lower, upper


def _enumerate(H, g, lower, upper):
    """The minimizer by trying all 3^n active sets (the KKT point is unique: H is SPD)."""
    n = g.shape[0]
    best, best_value = None, np.inf
    for labels in itertools.product((-1, 0, 1), repeat=n):
        labels = np.array(labels)
        u = np.where(labels < 0, lower, np.where(labels > 0, upper, 0.0))
        free = labels == 0
        if free.any():
            rhs = -(g + H[:, ~free] @ u[~free])[free]
            u[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
        if np.any(u < lower - 1e-12) or np.any(u > upper + 1e-12):
            continue
        value = 0.5 * u @ H @ u + g @ u
        if value < best_value:
            best, best_value = u, value
    return best


@pytest.mark.parametrize("seed", range(40))
def test_matches_enumeration_from_any_guess(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 6))
    H, g, lower, upper = _random_problem(rng, n)
    expected = _enumerate(H, g, lower, upper)
    for guess in (None, rng.uniform(lower, upper), np.zeros(n), upper.copy()):
        solution = solve_box_qp(H, g, lower, upper, guess)
        assert solution.converged
        np.testing.assert_allclose(solution.u, expected, rtol=0, atol=1e-10)
        assert solution.kkt < 1e-12
        # active entries sit exactly on their bound, to the last bit
        on_lower = solution.active < 0
        on_upper = solution.active > 0
        assert np.array_equal(solution.u[on_lower], lower[on_lower])
        assert np.array_equal(solution.u[on_upper], upper[on_upper])


def test_a_guess_just_inside_a_bound_lands_on_it() -> None:
    # ProxQP at a box corner: "solved" with u 6.5e-5 inside bounds where the optimum is on them
    H = np.array([[2.0, 0.3], [0.3, 1.0]])
    g = np.array([-100.0, 80.0])  # pulls u1 up and u2 down, far past the box
    lower, upper = np.array([-10.0, -10.0]), np.array([10.0, 10.0])
    solution = solve_box_qp(H, g, lower, upper, np.array([10.0 - 6.5e-5, -10.0 + 6.5e-5]))
    assert solution.u.tolist() == [10.0, -10.0]
    assert solution.iterations == 0
    assert solution.active.tolist() == [1, -1]


@pytest.mark.parametrize("magnitude", [1e8, 1e16, 1e300])
def test_huge_linear_terms_end_exactly_at_a_corner(magnitude: float) -> None:
    rng = np.random.default_rng(7)
    H, _, lower, upper = _random_problem(rng, 4)
    direction = rng.normal(size=4)
    solution = solve_box_qp(H, magnitude * direction, lower, upper)
    expected = np.where(direction > 0, lower, upper)  # a linear objective's corner
    assert np.array_equal(solution.u, expected)
    assert solution.converged


def test_an_interior_optimum_is_the_unconstrained_solve() -> None:
    rng = np.random.default_rng(3)
    H, g, lower, upper = _random_problem(rng, 3, g_scale=1e-3)
    solution = solve_box_qp(H, g, lower * 100, upper * 100)
    np.testing.assert_allclose(solution.u, np.linalg.solve(H, -g), rtol=1e-14, atol=1e-18)
    assert not solution.active.any()


def test_kkt_violation_sees_a_point_inside_the_bound() -> None:
    H = np.eye(2)
    g = np.array([-20.0, 0.0])
    lower, upper = -np.ones(2), np.ones(2)
    assert kkt_violation(H, g, lower, upper, np.array([1.0, 0.0])) < 1e-15
    assert kkt_violation(H, g, lower, upper, np.array([1.0 - 6.5e-5, 0.0])) > 0.5


def test_results_are_read_only() -> None:
    solution = solve_box_qp(np.eye(2), np.ones(2), -np.ones(2), np.ones(2))
    with pytest.raises(ValueError, match="read-only"):
        solution.u[0] = 1.0
