"""pa_osc.core.projection: the projector, its derivative, the constrained dynamics and J̇."""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
import pytest

from pa_osc import ProjectedState, Robot, project
from pa_osc.config.robot_params import CONVENTIONS
from tests.support.closed_form import ChainParams

FD_STEP = 1e-6  # [s] along q̇
FD_TOL = 1e-6  # relative
CASES = [(3, "y_cw"), (4, "y_ccw"), (5, "standard"), (7, "y_ccw"), (8, "standard")]


@functools.cache
def random_robot(n: int, convention: str) -> Robot:
    """A Robot with seeded random link parameters."""
    rng = np.random.default_rng([n, CONVENTIONS.index(convention), 11])
    return Robot.from_config(ChainParams.random(rng, n).config(convention))


def states(n: int, seed: int, count: int = 3):
    """Seeded random (q [rad], q̇ [rad/s]) with q̇ unconstrained."""
    rng = np.random.default_rng([seed, n])
    for _ in range(count):
        yield rng.uniform(-np.pi, np.pi, n), rng.uniform(-2.0, 2.0, n)


def admissible_states(robot: Robot, seed: int, count: int = 3):
    """Seeded random states with A(q) q̇ = 0 (q̇ replaced by P q̇)."""
    for q, dq in states(robot.n, seed, count):
        P = project(robot.terms(q, dq)).P
        yield q, P @ dq


def relative_error(value: np.ndarray, reference: np.ndarray) -> float:
    """max |value − reference| over max(1, max |reference|)."""
    scale = max(1.0, float(np.max(np.abs(reference))))
    return float(np.max(np.abs(np.asarray(value) - reference))) / scale


def tip_acceleration_fd(
    robot: Robot, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, step: float
) -> np.ndarray:
    """ẍ [m/s²] from x alone, along q(t) = q + t q̇ + ½ t² q̈ (same q̇, q̈ at t = 0).

    Central second differences of step ``step`` [s] and ``step/2``,
    Richardson-extrapolated to O(step⁴).
    """

    def second_difference(t: float) -> np.ndarray:
        x_plus = robot.ee_position(q + t * dq + 0.5 * t**2 * ddq)
        x_minus = robot.ee_position(q - t * dq + 0.5 * t**2 * ddq)
        return (x_plus - 2 * robot.ee_position(q) + x_minus) / t**2

    return (4 * second_difference(step / 2) - second_difference(step)) / 3


def projected(robot: Robot, q: np.ndarray, dq: np.ndarray) -> ProjectedState:
    return project(robot.terms(q, dq))


@pytest.mark.parametrize(("n", "convention"), CASES)
def test_derivatives_match_finite_differences(n: int, convention: str) -> None:
    robot = random_robot(n, convention)
    for q, dq in states(n, seed=1):
        state = projected(robot, q, dq)
        plus = projected(robot, q + FD_STEP * dq, dq)
        minus = projected(robot, q - FD_STEP * dq, dq)
        for name, derivative in (("A", "Adot"), ("P", "Pdot"), ("J", "Jdot")):
            numeric = (getattr(plus, name) - getattr(minus, name)) / (2 * FD_STEP)
            error = relative_error(getattr(state, derivative), numeric)
            assert error <= FD_TOL, f"{derivative}: {error:.2e} (N={n}, {convention})"


@pytest.mark.parametrize(("n", "convention"), CASES)
def test_projector_properties(n: int, convention: str) -> None:
    robot = random_robot(n, convention)
    for q, dq in states(n, seed=2):
        state = projected(robot, q, dq)
        P, A = state.P, state.A
        assert A.shape == (1, n)
        np.testing.assert_array_equal(A[0], robot.terms(q, dq).M[0])
        np.testing.assert_allclose(P, P.T, atol=1e-14)
        np.testing.assert_allclose(P @ P, P, atol=1e-12)
        np.testing.assert_allclose(A @ P, 0, atol=1e-12 * np.abs(A).max())
        np.testing.assert_allclose(A @ state.A_pinv, [[1.0]], atol=1e-12)
        assert np.linalg.matrix_rank(P) == n - 1
        # the projected velocity is admissible, and admissible velocities are fixed by P
        np.testing.assert_allclose(A @ (P @ dq), 0, atol=1e-12 * np.abs(A).max() * n)
        assert state.p1 == pytest.approx(float(A[0] @ dq))


@pytest.mark.parametrize(("n", "convention"), CASES)
def test_mbar_positive_definite_and_PB_full_rank(n: int, convention: str) -> None:
    robot = random_robot(n, convention)
    for q, dq in states(n, seed=3):
        state = projected(robot, q, dq)
        np.testing.assert_allclose(state.Mbar, state.Mbar.T, atol=0)
        assert np.linalg.eigvalsh(state.Mbar)[0] > 0
        PB = state.P @ robot.B
        singular = np.linalg.svd(PB, compute_uv=False)
        assert singular.shape == (n - 1,)
        assert singular[-1] > 1e-6 * singular[0]


@pytest.mark.parametrize(("n", "convention"), CASES)
def test_constrained_dynamics_hold_along_admissible_motion(n: int, convention: str) -> None:
    # q̈ from the true plant (ABA of M q̈ + h = B u), then the projected equation (paper eq. 10)
    robot = random_robot(n, convention)
    data = robot.model.createData()
    rng = np.random.default_rng([4, n])
    for q, dq in admissible_states(robot, seed=4):
        u = rng.uniform(-5.0, 5.0, n - 1)
        ddq = pin.aba(robot.model, data, q, dq, robot.B @ u)
        state = projected(robot, q, dq)
        residual = state.Mbar @ ddq + state.cbar - state.P @ robot.B @ u
        scale = max(1.0, float(np.max(np.abs(state.Mbar @ ddq))))
        assert np.max(np.abs(residual)) / scale <= 1e-11
        # momentum conservation: d/dt (A q̇) = Ȧ q̇ + A q̈ = 0 with joint 1 unactuated
        assert abs(float(state.Adot[0] @ dq + state.A[0] @ ddq)) <= 1e-11 * scale


@pytest.mark.parametrize(("n", "convention"), CASES)
def test_task_acceleration_along_admissible_motion(n: int, convention: str) -> None:
    robot = random_robot(n, convention)
    data = robot.model.createData()
    rng = np.random.default_rng([5, n])
    step = 2e-3  # [s] for the second difference of x along the trajectory
    for q, dq in admissible_states(robot, seed=5):
        u = rng.uniform(-5.0, 5.0, n - 1)
        ddq = pin.aba(robot.model, data, q, dq, robot.B @ u)
        state = projected(robot, q, dq)
        terms = state.terms
        np.testing.assert_allclose(state.dx, terms.Jx @ dq, atol=1e-12)
        xdd = state.J @ ddq + state.Jdot @ dq
        assert relative_error(xdd, terms.Jx @ ddq + terms.dJx @ dq) <= 1e-11
        assert relative_error(xdd, tip_acceleration_fd(robot, q, dq, ddq, step)) <= FD_TOL


def test_velocity_outside_the_constraint_is_seen_in_p1() -> None:
    robot = random_robot(4, "y_ccw")
    q = np.array([0.2, 0.4, -0.3, 1.0])
    dq = np.array([1.0, 0.0, 0.0, 0.0])
    state = projected(robot, q, dq)
    # p1 = A q̇ = M[0, 0] for a pure q̇1: the rotational inertia about joint 1
    assert state.p1 == pytest.approx(state.terms.M[0, 0])
    assert state.p1 > 0
    assert state.sigma_min() == pytest.approx(np.linalg.svd(state.J, compute_uv=False)[-1])
    assert state.n == 4
    np.testing.assert_array_equal(state.x, state.terms.x)


def _paper_cbar(state: ProjectedState) -> np.ndarray:
    """The paper's C̄ q̇ = P h + P M Ṗ q̇ + A⁺ Ȧ q̇ (exact only at p1 = 0)."""
    dq = state.terms.dq
    return (
        state.P @ state.terms.h
        + state.P @ state.terms.M @ state.Pdot @ dq
        + state.A_pinv @ (state.Adot @ dq)
    )


@pytest.mark.parametrize(("n", "convention"), CASES)
def test_constrained_dynamics_hold_with_nonzero_momentum(n: int, convention: str) -> None:
    """M̄ q̈ + c̄ = P B u with c̄ = P h + (I − P M) A⁺ Ȧ q̇, q̈ from ABA, any p1 = A q̇.

    The paper's form misses P M (d/dt A⁺) p1 and fails by far more than round-off.
    """
    robot = random_robot(n, convention)
    data = robot.model.createData()
    rng = np.random.default_rng([14, n])
    for q, dq in states(n, seed=14):
        u = rng.uniform(-5.0, 5.0, n - 1)
        ddq = pin.aba(robot.model, data, q, dq, robot.B @ u)
        state = projected(robot, q, dq)
        assert abs(state.p1) > 1e-2
        scale = max(1.0, float(np.max(np.abs(state.Mbar @ ddq))))
        residual = state.Mbar @ ddq + state.cbar - state.P @ robot.B @ u
        assert np.max(np.abs(residual)) / scale <= 1e-13
        old = state.Mbar @ ddq + _paper_cbar(state) - state.P @ robot.B @ u
        assert np.max(np.abs(old)) / scale > 1e-4
        # (I − P) q̈ = −A⁺ Ȧ q̇ for every p1
        np.testing.assert_allclose(
            (np.eye(n) - state.P) @ ddq, -state.A_pinv @ (state.Adot @ dq), atol=1e-12 * scale
        )
        # q̇ = P q̇ + A⁺ p1
        np.testing.assert_allclose(dq, state.P @ dq + state.A_pinv[:, 0] * state.p1, atol=1e-13)
        # the bias for an assumed velocity: bias_at(q̇) is c̄, bias_at(P q̇) the paper's at p1 = 0
        np.testing.assert_array_equal(state.bias_at(dq), state.cbar)


@pytest.mark.parametrize(("n", "convention"), CASES)
def test_the_two_cbar_forms_agree_at_zero_momentum(n: int, convention: str) -> None:
    robot = random_robot(n, convention)
    for q, dq in admissible_states(robot, seed=15):
        state = projected(robot, q, dq)
        scale = max(1.0, float(np.max(np.abs(state.cbar))))
        assert np.max(np.abs(state.cbar - _paper_cbar(state))) <= 1e-13 * scale


@pytest.mark.parametrize(("n", "convention"), CASES)
def test_task_velocity_and_acceleration_with_nonzero_momentum(n: int, convention: str) -> None:
    """ẋ = Jx q̇ (J q̇ misses Jx A⁺ p1) and ẍ = Jx q̈ + J̇x q̇, with the fast-kernel identity
    Jx M̄⁻¹ c̄ − J̇x q̇ = Jx M⁻¹ h − J̇x q̇ + Jx e₁ (Ȧ q̇ − h₁)/M₁₁."""
    robot = random_robot(n, convention)
    data = robot.model.createData()
    rng = np.random.default_rng([16, n])
    for q, dq in states(n, seed=16):
        u = rng.uniform(-5.0, 5.0, n - 1)
        ddq = pin.aba(robot.model, data, q, dq, robot.B @ u)
        state = projected(robot, q, dq)
        terms = state.terms
        np.testing.assert_allclose(state.dx, terms.Jx @ dq, atol=1e-13)
        assert relative_error(state.J @ dq, terms.Jx @ dq) > 1e-4
        xdd = terms.Jx @ ddq + terms.dJx @ dq
        assert relative_error(xdd, tip_acceleration_fd(robot, q, dq, ddq, 2e-3)) <= FD_TOL
        M, h, Jx = np.array(terms.M), np.array(terms.h), np.array(terms.Jx)
        lhs = Jx @ np.linalg.solve(state.Mbar, state.cbar) - terms.dJx @ dq
        rhs = Jx @ np.linalg.solve(M, h) - terms.dJx @ dq
        rhs += Jx[:, 0] * (float(state.Adot[0] @ dq) - h[0]) / M[0, 0]
        assert relative_error(lhs, rhs) <= 1e-11
