"""pa_osc.core.active_set: the active-set guess against enumeration, both implementations."""

from __future__ import annotations

import numpy as np
import pytest

from pa_osc.core import active_set

from test_core_box_qp import _enumerate, _random_problem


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
    for guess in (active_set.guess_floats, active_set.guess_arrays, active_set.guess):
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
    for guess in (active_set.guess_floats, active_set.guess_arrays):
        assert guess(H, g, (lower, upper), _band(lower, upper), wrong, 1.0) is None
    free_outside = rng.uniform(-0.5, 0.5, n)
    g_far = -5.0 * np.ones(n)  # optimum beyond the upper bound: free guess lands outside
    for guess in (active_set.guess_floats, active_set.guess_arrays):
        assert guess(H, g_far, (lower, upper), _band(lower, upper), free_outside, 1.0) is None
