"""pa_osc.core.active_set: the active-set guess against enumeration, both implementations."""

from __future__ import annotations

import numpy as np
import pytest

from pa_osc.core import active_set
from tests.core.test_core_box_qp import _enumerate, _random_problem


def _band(lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    width = 1e-3 * (upper - lower)
    return lower + width, upper - width


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6, 7])
@pytest.mark.parametrize("seed", range(8))
def test_guess_at_the_optimum_returns_the_enumerated_minimizer(n: int, seed: int) -> None:
    rng = np.random.default_rng(100 * n + seed)
    H, g, lower, upper = _random_problem(rng, n)
    exact = _enumerate(H, g, lower, upper)
    # ProxQP-like: the optimum a little inside its bounds (within the band)
    width = upper - lower
    near = exact + np.where(exact <= lower, 2e-5, 0.0) * width
    near -= np.where(exact >= upper, 2e-5, 0.0) * width
    unit = float(np.abs(H).max()) * float(max(np.abs(lower).max(), upper.max()))
    guesses = [active_set.guess_floats, active_set.guess_arrays, active_set.guess]
    if n == 2:
        guesses.append(active_set.guess_two)
    for guess in guesses:
        u = guess(H, g, (lower, upper), _band(lower, upper), near, unit)
        assert u is not None, guess.__name__
        np.testing.assert_allclose(u, exact, rtol=0, atol=1e-9 * (1 + np.abs(exact).max()))
        on_bound = (exact <= lower) | (exact >= upper)
        assert np.array_equal(u[on_bound], exact[on_bound])  # exactly on the bound


@pytest.mark.parametrize("n", [2, 3, 6])
def test_a_wrong_active_set_is_refused_by_both(n: int) -> None:
    rng = np.random.default_rng(7 + n)
    H = np.eye(n)
    g = -0.5 * np.ones(n)  # optimum u = 0.5 inside the box [-1, 1]
    lower, upper = -np.ones(n), np.ones(n)
    wrong = np.full(n, 0.99999)  # every entry near the upper bound: KKT fails there
    guesses = [active_set.guess_floats, active_set.guess_arrays]
    if n == 2:
        guesses.append(active_set.guess_two)
    for guess in guesses:
        assert guess(H, g, (lower, upper), _band(lower, upper), wrong, 1.0) is None
    free_outside = rng.uniform(-0.5, 0.5, n)
    g_far = -5.0 * np.ones(n)  # optimum beyond the upper bound: free guess lands outside
    for guess in guesses:
        assert guess(H, g_far, (lower, upper), _band(lower, upper), free_outside, 1.0) is None


def _rank_one_problem(rng: np.random.Generator, n: int, paper: bool):
    """A torque QP's H = α I − β w wᵀ from a random unit normal (P = I − n nᵀ), as the
    QP builds it in both modes."""
    normal = rng.normal(size=n + 1)
    normal /= np.linalg.norm(normal)
    P = np.eye(n + 1) - np.outer(normal, normal)
    r = 0.7
    H = np.eye(n) + 2 * r * P[1:, 1:] if paper else P[1:, 1:].copy()
    structure = active_set.RankOne(1 + 2 * r, 2 * r, normal[1:]) if paper else None
    structure = structure or active_set.RankOne(1.0, 1.0, normal[1:])
    g = 3.0 * rng.normal(size=n)
    upper = rng.uniform(0.1, 2.0, n)
    lower = -rng.uniform(0.1, 2.0, n)
    return H, g, lower, upper, structure


@pytest.mark.parametrize("paper", [False, True])
@pytest.mark.parametrize("n", [1, 2, 5, 7])
@pytest.mark.parametrize("seed", range(6))
def test_rank_one_guess_returns_the_enumerated_minimizer(paper: bool, n: int, seed: int) -> None:
    rng = np.random.default_rng(1000 * n + seed + (500 if paper else 0))
    H, g, lower, upper, structure = _rank_one_problem(rng, n, paper)
    exact = _enumerate(H, g, lower, upper)
    width = upper - lower
    near = exact + np.where(exact <= lower, 2e-5, 0.0) * width
    near -= np.where(exact >= upper, 2e-5, 0.0) * width
    u = active_set.guess_rank_one(H, g, (lower, upper), _band(lower, upper), near, 1.0, structure)
    assert u is not None
    np.testing.assert_allclose(u, exact, rtol=0, atol=1e-12 * (1 + np.abs(exact).max()))
    on_bound = (exact <= lower) | (exact >= upper)
    assert np.array_equal(u[on_bound], exact[on_bound])  # exactly on the bound
    # the dispatcher takes the same path above FLOAT_LIMIT and agrees below it
    routed = active_set.guess(H, g, (lower, upper), _band(lower, upper), near, 1.0, structure)
    assert routed is not None
    np.testing.assert_allclose(routed, u, rtol=0, atol=1e-12 * (1 + np.abs(u).max()))


def test_rank_one_guess_refuses_a_wrong_structure_and_a_wrong_active_set() -> None:
    rng = np.random.default_rng(3)
    n = 6
    H, g, lower, upper, structure = _rank_one_problem(rng, n, paper=False)
    exact = _enumerate(H, g, lower, upper)
    assert ((exact > lower) & (exact < upper)).any()  # a free entry: the structure matters
    band = _band(lower, upper)
    wrong_w = active_set.RankOne(1.0, 1.0, structure.w[::-1].copy())
    assert active_set.guess_rank_one(H, g, (lower, upper), band, exact, 1.0, wrong_w) is None
    flipped = np.where(exact >= upper, lower, upper)  # every entry on the other bound
    assert active_set.guess_rank_one(H, g, (lower, upper), band, flipped, 1.0, structure) is None


def test_the_two_entry_guess_matches_the_general_one_on_every_side() -> None:
    """Every pair of sides (lower, free, upper) for each entry, random SPD problems: the
    written-out guess gives the general guess's answer, or refuses with it."""
    rng = np.random.default_rng(11)
    lower, upper = np.array([-1.0, -2.0]), np.array([1.5, 1.0])
    band = _band(lower, upper)
    agreed = refused = 0
    for _ in range(1000):
        H, g, _, _ = _random_problem(rng, 2, g_scale=2.0)
        u = rng.choice([-1.0, 0.0, 1.0], size=2)
        near = np.where(u < 0, lower, np.where(u > 0, upper, rng.uniform(lower, upper)))
        general = active_set.guess_floats(H, g, (lower, upper), band, near, 1.0)
        two = active_set.guess_two(H, g, (lower, upper), band, near, 1.0)
        assert (general is None) == (two is None)
        if general is None:
            refused += 1
        else:
            np.testing.assert_allclose(two, general, rtol=0, atol=1e-12 * (1 + np.abs(g).max()))
            agreed += 1
    assert agreed > 30 and refused > 30
