"""pa_osc.core.qp.polish.guess: the active-set guess against enumeration, on H's entries and by
Sherman–Morrison on a rank-one Hessian."""

from __future__ import annotations

import numpy as np
import pytest

from pa_osc.core.qp.polish import guess
from pa_osc.core.qp.problem import RankOne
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
    # the limits as arrays and as float lists (as the torque QP keeps its own)
    for limits in ((lower, upper), (lower.tolist(), upper.tolist())):
        u = guess(H, g, limits, _band(lower, upper), near, unit)
        assert u is not None
        np.testing.assert_allclose(u, exact, rtol=0, atol=1e-9 * (1 + np.abs(exact).max()))
        on_bound = (exact <= lower) | (exact >= upper)
        assert np.array_equal(u[on_bound], exact[on_bound])  # exactly on the bound


@pytest.mark.parametrize("n", [2, 3, 6])
def test_a_wrong_active_set_is_refused(n: int) -> None:
    rng = np.random.default_rng(7 + n)
    H = np.eye(n)
    g = -0.5 * np.ones(n)  # optimum u = 0.5 inside the box [-1, 1]
    lower, upper = -np.ones(n), np.ones(n)
    wrong = np.full(n, 0.99999)  # every entry near the upper bound: KKT fails there
    assert guess(H, g, (lower, upper), _band(lower, upper), wrong, 1.0) is None
    free_outside = rng.uniform(-0.5, 0.5, n)
    g_far = -5.0 * np.ones(n)  # optimum beyond the upper bound: free guess lands outside
    assert guess(H, g_far, (lower, upper), _band(lower, upper), free_outside, 1.0) is None


def _rank_one_problem(rng: np.random.Generator, n: int, paper: bool):
    """A torque QP's H = α I − β w wᵀ from a random unit normal (P = I − n nᵀ), as the
    QP builds it in both modes."""
    normal = rng.normal(size=n + 1)
    normal /= np.linalg.norm(normal)
    P = np.eye(n + 1) - np.outer(normal, normal)
    r = 0.7
    H = np.eye(n) + 2 * r * P[1:, 1:] if paper else P[1:, 1:].copy()
    structure = RankOne(1 + 2 * r, 2 * r, normal[1:]) if paper else None
    structure = structure or RankOne(1.0, 1.0, normal[1:])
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
    u = guess(H, g, (lower, upper), _band(lower, upper), near, 1.0, structure)
    assert u is not None
    np.testing.assert_allclose(u, exact, rtol=0, atol=1e-12 * (1 + np.abs(exact).max()))
    on_bound = (exact <= lower) | (exact >= upper)
    assert np.array_equal(u[on_bound], exact[on_bound])  # exactly on the bound
    # the guess on H's entries, the general path, agrees
    general = guess(H, g, (lower, upper), _band(lower, upper), near, 1.0)
    assert general is not None
    np.testing.assert_allclose(general, u, rtol=0, atol=1e-12 * (1 + np.abs(u).max()))


def test_rank_one_guess_refuses_a_wrong_structure_and_a_wrong_active_set() -> None:
    rng = np.random.default_rng(3)
    n = 6
    H, g, lower, upper, structure = _rank_one_problem(rng, n, paper=False)
    exact = _enumerate(H, g, lower, upper)
    assert ((exact > lower) & (exact < upper)).any()  # a free entry: the structure matters
    band = _band(lower, upper)
    wrong_w = RankOne(1.0, 1.0, structure.w[::-1].copy())
    assert guess(H, g, (lower, upper), band, exact, 1.0, wrong_w) is None
    flipped = np.where(exact >= upper, lower, upper)  # every entry on the other bound
    assert guess(H, g, (lower, upper), band, flipped, 1.0, structure) is None


def test_the_two_entry_guess_on_every_side_is_the_minimizer_or_refuses() -> None:
    """Every pair of sides (lower, free, upper) for each entry, random SPD problems: the
    guess gives the enumerated minimizer exactly where those sides are its active set,
    and refuses everywhere else."""
    rng = np.random.default_rng(11)
    lower, upper = np.array([-1.0, -2.0]), np.array([1.5, 1.0])
    band = _band(lower, upper)
    agreed = refused = 0
    for _ in range(1000):
        H, g, _, _ = _random_problem(rng, 2, g_scale=2.0)
        sides = rng.choice([-1.0, 0.0, 1.0], size=2)
        near = np.where(sides < 0, lower, np.where(sides > 0, upper, rng.uniform(lower, upper)))
        exact = _enumerate(H, g, lower, upper)
        optimal = np.where(exact <= lower, -1.0, np.where(exact >= upper, 1.0, 0.0))
        u = guess(H, g, (lower, upper), band, near, 1.0)
        assert (u is not None) == bool(np.array_equal(sides, optimal))
        if u is None:
            refused += 1
        else:
            np.testing.assert_allclose(u, exact, rtol=0, atol=1e-12 * (1 + np.abs(g).max()))
            agreed += 1
    assert agreed > 30 and refused > 30


def test_the_written_out_two_entry_guess_is_the_general_guess_to_the_bit() -> None:
    """The two-entry branch against the general one on H's entries: the same problem
    with a third, decoupled entry held on its bound goes the general way; the first two
    entries agree bit for bit (or both refuse)."""
    rng = np.random.default_rng(12)
    lower, upper = np.array([-1.0, -2.0]), np.array([1.5, 1.0])
    lower3, upper3 = np.r_[lower, -0.5], np.r_[upper, 0.5]
    compared = 0
    for _ in range(500):
        H, g, _, _ = _random_problem(rng, 2, g_scale=2.0)
        H[1, 0] = H[0, 1]  # symmetric to the bit, as the torque QP builds it
        H3 = np.zeros((3, 3))
        H3[:2, :2], H3[2, 2] = H, 1.0
        g3 = np.r_[g, 1.0]  # the third entry's optimum −1 lies below its bound −0.5
        sides = rng.choice([-1.0, 0.0, 1.0], size=2)
        near = np.where(sides < 0, lower, np.where(sides > 0, upper, rng.uniform(lower, upper)))
        two = guess(H, g, (lower, upper), _band(lower, upper), near, 1.0)
        general = guess(H3, g3, (lower3, upper3), _band(lower3, upper3), np.r_[near, -0.5], 1.0)
        assert (two is None) == (general is None)
        if two is not None:
            assert general is not None and general[2] == -0.5
            np.testing.assert_array_equal(two, general[:2])
            compared += 1
    assert compared > 30
