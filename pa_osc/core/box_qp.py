"""An exact solver for small box-constrained QPs, to polish (or replace) ProxQP's answer.

    min_u ½ uᵀ H u + gᵀ u   s.t.  lower ≤ u ≤ upper,   H symmetric positive definite

ProxQP stops when its primal and dual residuals pass a tolerance; its test does not
check complementarity, so at a box corner it can report success with u a little inside
a bound where the optimum lies on it. For the N−1 torques of a PA^(N-1) arm the exact
answer is cheap: take the active set from the approximate solution, solve the reduced
system H_FF u_F = −(g + H_FA u_A)_F exactly, and verify the KKT conditions (free
entries inside the box, the multipliers of the active bounds of the right sign). When
the guess is wrong, a primal active-set method (Nocedal & Wright, Algorithm 16.3)
moves from it to the optimum in finitely many steps, every iterate feasible.

Every function here is pure numpy; nothing raises for finite H and g.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["BoxSolution", "kkt_violation", "solve_box_qp"]

_FREE, _LOWER, _UPPER = 0, -1, 1


@dataclass(frozen=True)
class BoxSolution:
    """The exact minimizer of a box QP.

    Attributes:
        u: the minimizer, (n,); active entries equal their bound exactly.
        active: −1 at the lower bound, +1 at the upper bound, 0 free, (n,) int.
        iterations: active-set changes made from the initial guess (0: the guess was
            right and one reduced solve sufficed).
        kkt: the KKT violation at ``u`` (see :func:`kkt_violation`), ≈ round-off.
        converged: the KKT conditions hold to the tolerance; False only if the
            iteration cap was hit (``u`` is then feasible and the best iterate).
    """

    u: np.ndarray
    active: np.ndarray
    iterations: int
    kkt: float
    converged: bool


def kkt_violation(
    H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray, u: np.ndarray
) -> float:
    """The largest violation of the box QP's optimality conditions at ``u``, relative.

    With r = H u + g: a free entry needs r = 0, one at its lower bound r ≥ 0, one at
    its upper bound r ≤ 0, and every entry must lie in the box. Each violation is
    divided by the problem's scale (‖H‖·max|u|, ‖g‖, 1) so the number is
    dimensionless: round-off is ~1e-15.
    """
    r = H.dot(u) + g
    at_lower = u <= lower
    at_upper = u >= upper
    stationarity = np.where(at_lower, np.minimum(r, 0.0), np.where(at_upper, np.maximum(r, 0.0), r))
    infeasible = np.maximum(lower - u, 0.0) + np.maximum(u - upper, 0.0)
    scale = max(
        float(np.abs(H).max()) * max(float(np.abs(u).max()), 1.0),
        float(np.abs(g).max()),
        1.0,
    )
    box = max(float(np.abs(upper - lower).max()), 1e-300)
    return max(float(np.abs(stationarity).max()) / scale, float(infeasible.max()) / box)


def solve_box_qp(
    H: np.ndarray,
    g: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    guess: np.ndarray | None = None,
    *,
    snap: float = 1e-4,
    tol: float = 1e-12,
    max_iter: int | None = None,
) -> BoxSolution:
    """The exact minimizer of ½uᵀHu + gᵀu on [lower, upper], from an approximate ``guess``.

    Args:
        H: Hessian, (n, n), symmetric positive definite.
        g: linear term, (n,).
        lower: lower bounds, (n,), lower < upper.
        upper: upper bounds, (n,).
        guess: an approximate solution (ProxQP's); the unconstrained minimizer clipped
            to the box if None.
        snap: entries of the guess within ``snap`` × (upper − lower) of a bound start
            on it.
        tol: relative tolerance of the multiplier signs and of a zero step.
        max_iter: cap on active-set changes (default 10 n + 10).

    Returns:
        The :class:`BoxSolution`; every iterate is feasible, so even a capped run
        returns torques inside the limits.
    """
    n = g.shape[0]
    width = upper - lower
    if guess is None:
        guess = np.linalg.solve(H, -g)
    u = np.clip(np.asarray(guess, dtype=float), lower, upper)
    active = np.zeros(n, dtype=np.int8)
    active[u <= lower + snap * width] = _LOWER
    active[u >= upper - snap * width] = _UPPER
    scale = max(float(np.abs(H).max()) * max(float(np.abs(u).max()), 1.0), float(np.abs(g).max()))
    scale = max(scale, 1e-300)
    cap = 10 * n + 10 if max_iter is None else max_iter
    changes = 0
    while True:
        u = np.where(active == _LOWER, lower, np.where(active == _UPPER, upper, u))
        free = active == _FREE
        r = H.dot(u) + g
        step = np.zeros(n)
        if free.any():
            step[free] = np.linalg.solve(H[np.ix_(free, free)], -r[free])
        if np.abs(step).max() <= tol * max(float(np.abs(u).max()), float(width.max())):
            # at the minimizer on the current working set: polish, then check the signs
            u = u + step
            r = H.dot(u) + g
            multipliers = np.where(active == _LOWER, r, np.where(active == _UPPER, -r, np.inf))
            worst = int(np.argmin(multipliers))
            if multipliers[worst] >= -tol * scale or changes >= cap:
                break
            active[worst] = _FREE  # this bound pulls the wrong way: release it
            changes += 1
            continue
        # move towards the working-set minimizer until a bound blocks
        alpha, blocking, side = 1.0, -1, _FREE
        for i in np.flatnonzero(free & (step != 0.0)):
            bound, which = (lower[i], _LOWER) if step[i] < 0 else (upper[i], _UPPER)
            reach = (bound - u[i]) / step[i]
            if reach < alpha:
                alpha, blocking, side = max(reach, 0.0), int(i), which
        u = np.clip(u + alpha * step, lower, upper)
        if blocking >= 0:
            active[blocking] = side
            changes += 1
            if changes >= cap:
                break
    u = np.where(active == _LOWER, lower, np.where(active == _UPPER, upper, u))
    kkt = kkt_violation(H, g, lower, upper, u)
    labels = active.astype(int)
    u.setflags(write=False)
    labels.setflags(write=False)
    return BoxSolution(u, labels, changes, kkt, kkt <= 1e-9)
