"""pa_osc.core.qp: the torque QP of eq. 26 against closed forms, KKT enumeration and its errors."""

from __future__ import annotations

import copy
import functools
import itertools
from pathlib import Path

import numpy as np
import pytest

from pa_osc import ConfigError, QPError, Robot, project
from pa_osc.core.controller import OperationalSpaceController
from pa_osc.core.laws import InverseDynamicsLaw, PDLaw
from pa_osc.core.objectives import JointRangeObjective
from pa_osc.core.qp import QPResult, QPSettings, TorqueQP, TorqueQPProblem
from pa_osc.core.tasks import SetPoint

ROOT = Path(__file__).resolve().parents[2]
ROBOTS = {
    "pa2": ROOT / "configs/robots/pa2.yaml",
    "pa3": ROOT / "configs/robots/pa3.yaml",
    "pa2_y_cw": ROOT / "configs/robots/pa2_y_cw.yaml",
}
HUGE = 1e9  # [N·m]: a box that never binds


@functools.cache
def robot(name: str) -> Robot:
    if name in ROBOTS:
        return Robot.from_config(ROBOTS[name])
    return Robot.uniform(int(name.removeprefix("uniform")), convention="y_ccw")


def random_cases(name: str, seed: int, count: int = 5):
    """Seeded (P, τ_osc, B) from real states of the robot: q, q̇ and τ random."""
    arm = robot(name)
    rng = np.random.default_rng([seed, arm.n])
    for _ in range(count):
        q = rng.uniform(-np.pi, np.pi, arm.n)
        dq = rng.uniform(-2.0, 2.0, arm.n)
        P = np.array(project(arm.terms(q, dq)).P)
        yield P, rng.normal(0.0, 10.0, arm.n), np.array(arm.B)


def box(n_active: int, limit: float) -> tuple[np.ndarray, np.ndarray]:
    return -np.full(n_active, limit), np.full(n_active, limit)


def arm_qp(n_active: int, *args, **kwargs) -> TorqueQP:
    """The torque QP of a PA^(N-1): B = [0; I], the motors 1…N−1."""
    return TorqueQP(range(1, n_active + 1), *args, **kwargs)


def solved(qp: TorqueQP, P: np.ndarray, tau: np.ndarray) -> QPResult:
    """Build, solve, and the result."""
    return result_of(qp, qp.build(P, tau))


def result_of(qp: TorqueQP, problem: TorqueQPProblem) -> QPResult:
    return qp.result(qp.solve(problem), problem)


NAMES = ["pa2", "pa3", "uniform5", "uniform7"]


@pytest.mark.parametrize("name", NAMES)
def test_pb_has_full_column_rank_and_exact_hessian_is_positive_definite(name: str) -> None:
    for P, tau, B in random_cases(name, seed=1):
        n_active = B.shape[1]
        singular = np.linalg.svd(P @ B, compute_uv=False)
        assert singular.shape == (n_active,)
        assert singular[-1] > 1e-3, f"P B is rank-deficient: σ = {singular}"
        problem = arm_qp(n_active, *box(n_active, HUGE), QPSettings(mode="exact")).build(P, tau)
        np.testing.assert_allclose(problem.H, B.T @ P @ B, atol=1e-14)
        assert np.min(np.linalg.eigvalsh(problem.H)) > 1e-6


@pytest.mark.parametrize("name", NAMES)
def test_exact_mode_without_limits_realizes_p_tau(name: str) -> None:
    worst = 0.0
    for P, tau, B in random_cases(name, seed=2):
        qp = arm_qp(B.shape[1], *box(B.shape[1], HUGE), QPSettings(mode="exact"))
        result = solved(qp, P, tau)
        copied = copy.deepcopy(result)  # taken before realized (deferred) is first read
        residual = np.linalg.norm(P @ B @ result.u - P @ tau)
        assert residual <= 1e-9
        np.testing.assert_allclose(result.realized, P @ (B @ result.u - tau), atol=1e-12)
        np.testing.assert_array_equal(copied.realized, result.realized)
        assert result.realization_error == pytest.approx(residual, abs=1e-12)
        assert result.status == "PROXQP_SOLVED" and result.status_code == 0
        assert not np.any(result.saturated)
        worst = max(worst, residual)
    assert worst <= 1e-9


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("r", [0.5, 1.5, 50.0])
def test_paper_mode_matches_the_closed_form_regularized_solution(name: str, r: float) -> None:
    for P, tau, B in random_cases(name, seed=3):
        n_active = B.shape[1]
        qp = arm_qp(n_active, *box(n_active, HUGE), QPSettings(mode="paper", r=r))
        result = solved(qp, P, tau)
        closed = np.linalg.solve(np.eye(n_active) + 2 * r * B.T @ P @ B, 2 * r * B.T @ P @ tau)
        np.testing.assert_allclose(result.u, closed, atol=1e-8)
        # the ½‖u‖² term biases the torques: not an exact realization
        assert result.realization_error > 1e-6


@pytest.mark.parametrize("name", ["pa2", "pa3", "uniform5"])
def test_paper_mode_realization_error_shrinks_as_r_grows(name: str) -> None:
    weights = [0.1, 1.0, 10.0, 100.0, 1000.0]
    for P, tau, B in random_cases(name, seed=4, count=3):
        n_active = B.shape[1]
        errors = [
            solved(
                arm_qp(n_active, *box(n_active, HUGE), QPSettings(mode="paper", r=r)), P, tau
            ).realization_error
            for r in weights
        ]
        assert all(b < a for a, b in itertools.pairwise(errors)), errors
        # and the exact mode is the r → ∞ limit
        exact = solved(arm_qp(n_active, *box(n_active, HUGE), QPSettings(mode="exact")), P, tau)
        assert exact.realization_error < errors[-1]


def solve_box_qp_by_enumeration(
    H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The unique minimizer of ½uᵀHu + gᵀu on a box (H ≻ 0), by trying every active set.

    Returns the minimizer and the mask of the bounds that are active at it.
    """
    n = g.shape[0]
    for assignment in itertools.product((-1, 0, 1), repeat=n):
        side = np.array(assignment)
        u = np.where(side < 0, lower, np.where(side > 0, upper, 0.0))
        free = side == 0
        if np.any(free):
            rhs = -g[free] - H[np.ix_(free, ~free)] @ u[~free]
            u[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
        gradient = H @ u + g
        feasible = np.all(u[free] > lower[free]) and np.all(u[free] < upper[free])
        # multipliers of the active bounds must push into the box
        stationary = np.all(gradient[side > 0] <= 0) and np.all(gradient[side < 0] >= 0)
        if feasible and stationary:
            return u, side != 0
    raise AssertionError("no active set satisfies the KKT conditions")


@pytest.mark.parametrize("mode", ["paper", "exact"])
@pytest.mark.parametrize("name", ["pa2", "pa3", "uniform5"])
def test_box_limits_hold_when_they_bind_and_saturated_names_the_joints(
    name: str, mode: str
) -> None:
    binding = 0
    rng = np.random.default_rng(5)
    for P, tau, B in random_cases(name, seed=5, count=6):
        n_active = B.shape[1]
        lower = -rng.uniform(0.5, 3.0, n_active)
        upper = rng.uniform(0.5, 3.0, n_active)
        settings = QPSettings(mode=mode, r=2.0)
        qp = arm_qp(n_active, lower, upper, settings)
        result = solved(qp, P, 5.0 * tau)
        tol = 1e-9
        assert np.all(result.u >= lower - tol) and np.all(result.u <= upper + tol)
        problem = qp.build(P, 5.0 * tau)
        expected_u, active = solve_box_qp_by_enumeration(problem.H, problem.g, lower, upper)
        np.testing.assert_allclose(result.u, expected_u, atol=1e-7)
        np.testing.assert_array_equal(result.saturated, active)
        binding += int(np.any(active))
    assert binding >= 3, "the cases should exercise binding limits"


@pytest.mark.parametrize(
    ("lower", "upper"),
    [
        ([0.5, 1.0], [2.0, 2.0]),  # u_min > 0
        ([-1.0, -1.0], [1.0, -0.5]),  # u_max < 0
        ([-1.0, 0.0], [1.0, 0.0]),  # u_min = u_max
    ],
)
def test_limits_of_the_wrong_sign_are_refused_with_the_fix(lower, upper) -> None:
    with pytest.raises(ConfigError, match=r"u_min ≤ 0 ≤ u_max and u_min < u_max") as info:
        arm_qp(2, np.array(lower), np.array(upper))
    assert "give the limits as (−|u|max, +|u|max)" in str(info.value)


def test_limits_of_the_wrong_length_are_refused() -> None:
    with pytest.raises(ConfigError, match="need 3 entries each"):
        arm_qp(3, -np.ones(2), np.ones(2))


@pytest.mark.parametrize(
    "kwargs",
    [{"mode": "magic"}, {"r": 0.0}, {"r": float("nan")}, {"eps_abs": 0.0}, {"max_iter": 0}],
)
def test_bad_qp_settings_are_refused(kwargs) -> None:
    with pytest.raises(ConfigError):
        QPSettings(**kwargs)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_tau_raises_qp_error_carrying_the_problem(bad: float) -> None:
    P, tau, _ = next(random_cases("pa2", seed=6, count=1))
    tau[1] = bad
    qp = arm_qp(2, *box(2, 10.0))
    with pytest.raises(QPError, match="non-finite") as info:
        qp.solve(qp.build(P, tau))
    problem = info.value.problem
    assert isinstance(problem, TorqueQPProblem)
    assert not np.all(np.isfinite(problem.tau_osc))
    np.testing.assert_array_equal(problem.P, P)
    assert info.value.status == "INVALID_DATA"


def test_a_qp_stopped_before_convergence_falls_back_to_the_exact_box_solver() -> None:
    # limits that bind hard need several ProxQP iterations; one is not enough
    P, tau, _ = next(random_cases("pa3", seed=7, count=1))
    settings = QPSettings(mode="paper", r=1.0, max_iter=1, eps_abs=1e-14)
    qp = arm_qp(3, *box(3, 0.5), settings)
    result = solved(qp, P, 100.0 * tau)
    assert result.proxqp_status == "PROXQP_MAX_ITER_REACHED"
    assert result.status == "BOX_QP_SOLVED"
    assert result.status_code == 0
    assert result.refinement == "fallback"
    expected, _ = solve_box_qp_by_enumeration(
        result.problem.H, result.problem.g, result.problem.lower, result.problem.upper
    )
    np.testing.assert_allclose(result.u, expected, atol=1e-12)
    # the same problem solves with the default iteration cap, to the same u
    fine = arm_qp(3, *box(3, 0.5), QPSettings(mode="paper", r=1.0, eps_abs=1e-14))
    solution = solved(fine, P, 100.0 * tau)
    assert solution.status == "PROXQP_SOLVED"
    np.testing.assert_allclose(solution.u, result.u, atol=1e-12)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # gᵀg at 1e300
@pytest.mark.parametrize("mode", ["paper", "exact"])
@pytest.mark.parametrize("magnitude", [1e8, 1e16, 1e300])
def test_huge_tau_gives_the_feasible_corner_without_raising(mode: str, magnitude: float) -> None:
    """τ_osc of 1e16 N·m once exhausted ProxQP's iterations; scaled, it solves at once."""
    for P, tau, _ in random_cases("pa3", seed=21, count=3):
        direction = tau / np.max(np.abs(tau))
        qp = arm_qp(3, *box(3, 10.0), QPSettings(mode=mode, r=1.5))
        result = solved(qp, P, magnitude * direction)
        assert result.status_code == 0
        assert result.scale > 1.0
        assert np.all(np.abs(result.u) <= 10.0)
        # the scaled problem has the same minimizer; far out, most of it on the box
        expected, active = solve_box_qp_by_enumeration(
            result.problem.H / result.scale,
            result.problem.g / result.scale,
            result.problem.lower,
            result.problem.upper,
        )
        assert active.any()
        np.testing.assert_allclose(result.u, expected, atol=1e-12)
        np.testing.assert_array_equal(result.u[active], expected[active])


def test_an_unscaled_problem_keeps_its_data() -> None:
    for P, tau, _ in random_cases("pa3", seed=22, count=3):
        result = solved(arm_qp(3, *box(3, HUGE), QPSettings(mode="exact")), P, tau)
        assert result.scale == 1.0
        assert result.refinement == ""
        assert result.polish_shift == 0.0


@pytest.mark.parametrize("mode", ["paper", "exact"])
@pytest.mark.parametrize("name", ["pa3", "uniform7"])
def test_a_solution_near_a_bound_is_polished_onto_it(mode: str, name: str) -> None:
    """Boxes that bind: every entry the optimum puts on a bound equals it exactly (on
    Python floats at 3 motors, by the rank-one guess at 6)."""
    for P, tau, B in random_cases(name, seed=23, count=6):
        n_active = B.shape[1]
        qp = arm_qp(n_active, *box(n_active, 1.0), QPSettings(mode=mode, r=1.5))
        result = solved(qp, P, 5.0 * tau)
        problem = result.problem
        expected, active = solve_box_qp_by_enumeration(
            problem.H, problem.g, problem.lower, problem.upper
        )
        assert active.any()
        assert result.refinement == "polished"
        np.testing.assert_allclose(result.u, expected, atol=1e-12)
        np.testing.assert_array_equal(np.abs(result.u[active]), 1.0)
        assert np.array_equal(result.saturated, active)


def test_build_returns_the_inspectable_problem_without_solving() -> None:
    P, tau, B = next(random_cases("pa3", seed=8, count=1))
    r = 3.0
    problem = arm_qp(3, *box(3, 10.0), QPSettings(mode="paper", r=r)).build(P, tau)
    np.testing.assert_allclose(problem.H, np.eye(3) + 2 * r * B.T @ P @ B, atol=1e-13)
    np.testing.assert_allclose(problem.g, -2 * r * B.T @ P @ tau, atol=1e-12)
    np.testing.assert_array_equal(problem.lower, -10.0)
    np.testing.assert_array_equal(problem.upper, 10.0)
    assert problem.mode == "paper"


def test_warm_started_solves_agree_with_cold_ones() -> None:
    warm = arm_qp(3, *box(3, 2.0), QPSettings(mode="paper", r=1.5, warm_start=True))
    for P, tau, _ in random_cases("pa3", seed=9, count=6):
        cold = arm_qp(3, *box(3, 2.0), QPSettings(mode="paper", r=1.5, warm_start=False))
        np.testing.assert_allclose(
            solved(warm, P, 3.0 * tau).u, solved(cold, P, 3.0 * tau).u, atol=1e-8
        )


@pytest.mark.parametrize("mode", ["paper", "exact"])
@pytest.mark.parametrize(("name", "law"), [("pa2_y_cw", "pd"), ("pa2", "id"), ("pa3", "id+h")])
def test_equilibrium_gives_zero_tau_and_zero_torque(name: str, law: str, mode: str) -> None:
    arm = robot(name)
    rng = np.random.default_rng(10)
    for _ in range(3):
        q = rng.uniform(-np.pi, np.pi, arm.n)
        target = arm.ee_position(q)  # the set-point is where the arm already is
        if law == "pd":
            control_law = PDLaw(50.0, 50.0)
        else:
            secondary = None
            if law == "id+h":
                secondary = JointRangeObjective((0, 2, 3), (-np.pi,) * 3, (np.pi,) * 3, k0=10.0)
            # the paper's form: with damping k_n the secondary task's q̈0 = k_n q̇0 ≠ 0
            # at rest (it drives the self-motion down ∇H), so the arm is not at rest
            control_law = InverseDynamicsLaw(
                100.0, 100.0, secondary=secondary, null_space_damping=0.0
            )
        controller = OperationalSpaceController(
            arm, control_law, SetPoint(target), qp=QPSettings(mode=mode, r=1.5)
        )
        step = controller.step(0.0, q, np.zeros(arm.n))
        assert step.err == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose(step.tau_osc, 0.0, atol=1e-12)
        np.testing.assert_allclose(step.u, 0.0, atol=1e-9)


@pytest.mark.parametrize("mode", ["paper", "exact"])
def test_a_problem_with_other_limits_is_solved_within_its_own_box(mode: str) -> None:
    """Solving problems with different boxes on one QP: each result honours its own box.

    A warm start across a box change once returned the previous box's solution,
    because the old multipliers still passed ProxQP's residual test.
    """
    for P, tau, B in random_cases("pa3", seed=11, count=3):
        n_active = B.shape[1]
        qp = arm_qp(n_active, *box(n_active, HUGE), QPSettings(mode=mode))
        wide = qp.build(P, tau)
        free = qp.solve(wide)
        half = np.abs(free) * np.array([0.5, 2.0, 2.0]) + 1e-3  # only the first bound binds
        narrow = wide._replace(lower=-half, upper=half)
        for problem in (narrow, wide, narrow, wide):
            result = result_of(qp, problem)
            expected, active = solve_box_qp_by_enumeration(
                problem.H, problem.g, problem.lower, problem.upper
            )
            np.testing.assert_allclose(result.u, expected, atol=1e-7)
            assert active.any() == (problem is narrow)


@pytest.mark.parametrize("mode", ["paper", "exact"])
def test_the_rank_one_structure_read_off_p_is_the_hessian(mode: str) -> None:
    """H = α I − β w wᵀ with w from P's unactuated row: the polish's O(n) guess relies on it."""
    r = 1.5
    for P, tau, B in random_cases("uniform7", seed=31, count=4):
        n_active = B.shape[1]
        qp = arm_qp(n_active, *box(n_active, 1.0), QPSettings(mode=mode, r=r))
        problem = qp.build(P, tau)
        for scale in (1.0, 250.0):
            beta = (2 * r if mode == "paper" else 1.0) / scale
            alpha = 1.0 / scale + beta if mode == "paper" else beta
            structure = qp.selection.rank_one(P, alpha, beta)
            assert structure is not None
            rebuilt = alpha * np.eye(n_active) - beta * np.outer(structure.w, structure.w)
            np.testing.assert_allclose(rebuilt, problem.H / scale, rtol=0, atol=1e-14)


def test_the_rank_one_structure_is_found_wherever_the_one_unactuated_coordinate_is() -> None:
    """B leaving out coordinate 3 of 7: BᵀPB = I − w wᵀ from P's row 3; with two left
    out there is no such structure."""
    rng = np.random.default_rng(32)
    for _ in range(5):
        normal = rng.normal(size=7)
        normal /= np.linalg.norm(normal)
        P = np.eye(7) - np.outer(normal, normal)
        actuated = [0, 1, 2, 4, 5, 6]
        qp = TorqueQP(actuated, *box(6, 1.0), QPSettings(mode="exact"))
        problem = qp.build(P, rng.normal(size=7))
        np.testing.assert_array_equal(problem.H, P[np.ix_(actuated, actuated)])
        structure = qp.selection.rank_one(P, 1.0, 1.0)
        assert structure is not None
        rebuilt = np.eye(6) - np.outer(structure.w, structure.w)
        np.testing.assert_allclose(rebuilt, problem.H, rtol=0, atol=1e-14)
        assert TorqueQP([0, 2, 4, 6], *box(4, 1.0)).selection.rank_one(P, 1.0, 1.0) is None


@pytest.mark.parametrize("mode", ["paper", "exact"])
def test_any_selection_b_is_the_same_qp_against_enumeration(mode: str) -> None:
    """Unordered, non-contiguous actuated indices: H = BᵀPB (+ I), g = −BᵀPτ, the
    answer the enumerated minimizer, and realized = P(Bu − τ), for k = 1 and k = 2."""
    rng = np.random.default_rng(33)
    for passive in ([3], [1, 5]):
        actuated = [i for i in (6, 0, 4, 2, 1, 5, 3) if i not in passive]
        m = len(actuated)
        B = np.eye(7)[:, actuated]
        for _ in range(6):
            S = rng.normal(size=(len(passive), 7))
            P = np.eye(7) - S.T @ np.linalg.solve(S @ S.T, S)
            tau = rng.normal(0.0, 6.0, 7)
            qp = TorqueQP(actuated, *box(m, 1.0), QPSettings(mode=mode, r=1.5))
            result = solved(qp, P, tau)
            H, g = result.problem.H, result.problem.g
            c = 3.0 if mode == "paper" else 1.0
            np.testing.assert_allclose(H, c * B.T @ P @ B + (mode == "paper") * np.eye(m))
            np.testing.assert_allclose(g, -c * B.T @ P @ tau, atol=1e-12)
            expected, active = solve_box_qp_by_enumeration(H, g, *box(m, 1.0))
            np.testing.assert_allclose(result.u, expected, atol=1e-12)
            np.testing.assert_array_equal(result.saturated, active)
            np.testing.assert_allclose(result.realized, P @ (B @ result.u - tau), atol=1e-12)


@pytest.mark.parametrize("actuated", [[], [1, 1], [-1, 2]])
def test_bad_actuated_indices_are_refused_with_the_fix(actuated: list[int]) -> None:
    with pytest.raises(ConfigError, match="distinct velocity indices") as info:
        TorqueQP(actuated, *box(max(len(actuated), 1), 1.0))
    assert "range(1, n)" in str(info.value)


@pytest.mark.parametrize("mode", ["paper", "exact"])
def test_a_checked_problem_solves_as_an_unchecked_one(mode: str) -> None:
    """checked=True (the PA² float step's: finite, gᵀg below the threshold) skips only
    the screen: the same u, bit for bit, and the same report."""
    settings = QPSettings(mode=mode, r=1.5)
    plain, checked = arm_qp(3, *box(3, 1.0), settings), arm_qp(3, *box(3, 1.0), settings)
    for P, tau, _ in random_cases("pa3", seed=34, count=6):
        problem = plain.build(P, 3.0 * tau)
        assert problem.g.dot(problem.g) <= plain.scale_threshold
        np.testing.assert_array_equal(plain.solve(problem), checked.solve(problem, checked=True))
        assert plain.report.refinement == checked.report.refinement
        assert plain.report.status == checked.report.status
