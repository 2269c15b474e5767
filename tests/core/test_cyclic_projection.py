"""project() for k passive rows: the Generalized Jacobian, finite differences, the k = 1 case."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pa_osc import Robot, project
from pa_osc.core.model import RobotModel
from tests.support.cyclic_cases import planar_space_robot, random_state, ur5_space_robot
from tests.support.reference_laws import formed_projection

ROBOTS = {"planar": planar_space_robot, "free": ur5_space_robot}
SEEDS = range(5)


@pytest.mark.parametrize("base", list(ROBOTS))
@pytest.mark.parametrize("seed", SEEDS)
def test_the_task_jacobian_is_the_generalized_jacobian(base: str, seed: int) -> None:
    """Umetani & Yoshida (1989): with H_b v_b + H_bm q̇_m = 0 the tip moves with
    ẋ = (J_m − J_b H_b⁻¹ H_bm) q̇_m. J = Jx P gives the same on admissible velocities,
    and on any velocity v it gives J* applied to the joint part of P v."""
    robot = ROBOTS[base]()
    q, v = random_state(robot, seed)
    state = project(robot.terms(q, v))
    k, M, Jx = robot.k, np.asarray(state.terms.M), np.asarray(state.terms.Jx)
    H_b, H_bm = M[:k, :k], M[:k, k:]
    J_star = Jx[:, k:] - Jx[:, :k] @ np.linalg.solve(H_b, H_bm)
    rng = np.random.default_rng(100 + seed)
    joint_rates = rng.uniform(-1, 1, robot.nv - k)
    admissible = np.concatenate([-np.linalg.solve(H_b, H_bm @ joint_rates), joint_rates])
    assert np.abs(state.A @ admissible).max() < 1e-12 * np.abs(M).max()
    scale = np.abs(J_star @ joint_rates).max()
    np.testing.assert_allclose(
        state.J @ admissible, J_star @ joint_rates, rtol=0, atol=1e-10 * max(1, scale)
    )
    np.testing.assert_allclose(state.J @ v, J_star @ (state.P @ v)[k:], rtol=0, atol=1e-10)


@pytest.mark.parametrize("base", list(ROBOTS))
@pytest.mark.parametrize("seed", SEEDS)
def test_the_projection_identities_hold(base: str, seed: int) -> None:
    robot = ROBOTS[base]()
    state = project(robot.terms(*random_state(robot, seed)))
    P, n = state.P, robot.nv
    assert np.abs(P @ P - P).max() < 1e-12
    assert np.abs(P - P.T).max() == 0.0
    assert np.linalg.matrix_rank(P) == n - robot.k
    assert np.abs(state.A @ P).max() < 1e-11
    assert np.abs(state.A @ state.Nc).max() < 1e-11
    # N_c is the inverse of P M P on the range of P: P M̄⁻¹ P = N_c
    np.testing.assert_allclose(P @ np.linalg.inv(state.Mbar) @ P, state.Nc, rtol=0, atol=1e-10)
    # the whole inverse, as the ID law uses it: M̄⁻¹ = N_c + (I − P)
    identity = np.eye(P.shape[0])
    np.testing.assert_allclose(
        np.linalg.inv(state.Mbar), state.Nc + identity - P, rtol=0, atol=1e-10
    )
    assert np.linalg.eigvalsh(state.Mbar)[0] > 0


def _shifted(robot: RobotModel, q: np.ndarray, v: np.ndarray, eps: float):
    """The projection at q ⊕ eps v (same v): for central differences along the motion."""
    return project(robot.terms(pin.integrate(robot.model, q, eps * v), v))


@pytest.mark.parametrize("base", list(ROBOTS))
@pytest.mark.parametrize("seed", SEEDS)
def test_time_derivatives_match_central_differences(base: str, seed: int) -> None:
    """Ȧ = S(C + Cᵀ), Ṗ = −(A⁺ȦP + (A⁺ȦP)ᵀ) and J̇ = J̇x P + Jx Ṗ against
    (X(q ⊕ εv) − X(q ⊕ −εv)) / 2ε (the error is O(ε²) ≈ 1e-8 relative at ε = 1e-5)."""
    robot = ROBOTS[base]()
    q, v = random_state(robot, seed)
    state = project(robot.terms(q, v))
    eps = 1e-5
    plus, minus = _shifted(robot, q, v, eps), _shifted(robot, q, v, -eps)
    for name, rate in (("A", "Adot"), ("P", "Pdot"), ("J", "Jdot")):
        fd = (getattr(plus, name) - getattr(minus, name)) / (2 * eps)
        exact = getattr(state, rate)
        scale = max(1.0, np.abs(exact).max())
        assert np.abs(fd - exact).max() < 1e-7 * scale, name


@pytest.mark.parametrize("base", list(ROBOTS))
def test_the_constrained_dynamics_hold_for_the_true_acceleration(base: str) -> None:
    """M̄ v̇ + c̄ = P B u with v̇ from ABA at zero momentum (A v = 0).

    At non-zero momentum a floating base's S M v (its momentum in its own, turning
    frame) is not constant, d/dt h_b = −v_b ×* h_b, so A v̇ + Ȧ v ≠ 0: out of scope.
    """
    robot = ROBOTS[base]()
    rng = np.random.default_rng(7)
    for seed in SEEDS:
        q, v = random_state(robot, seed)
        v = project(robot.terms(q, v)).P @ v  # zero momentum
        u = rng.uniform(-1, 1, len(robot.actuated))
        accel = pin.aba(robot.model, robot.model.createData(), q, v, robot.B @ u)
        state = project(robot.terms(q, v))
        residual = state.Mbar @ accel + state.cbar - state.P @ robot.B @ u
        assert np.abs(residual).max() < 1e-10 * max(1.0, np.abs(state.cbar).max())


def test_the_k1_case_equals_the_pa_projection() -> None:
    """On a PA² arm, k = 1 with S = e₁ᵀ: every matrix equals pa_osc.project's to 1e-12."""
    robot = Robot.uniform(3, convention="standard")
    rng = np.random.default_rng(3)
    for _ in range(5):
        terms = robot.terms(rng.uniform(-np.pi, np.pi, 3), rng.uniform(-1, 1, 3))
        fast, general = project(terms), formed_projection(terms, (0,))
        for name in ("A", "Adot", "A_pinv", "P", "Pdot", "Mbar", "cbar", "J", "Jdot"):
            np.testing.assert_allclose(
                np.asarray(getattr(general, name)).reshape(np.shape(getattr(fast, name))),
                getattr(fast, name),
                rtol=0,
                atol=1e-12,
                err_msg=name,
            )
        Minv = np.asarray(terms.Minv)
        Nc = Minv - np.outer([1, 0, 0], [1, 0, 0]) / terms.M[0, 0]
        np.testing.assert_allclose(general.Nc, Nc, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast.Nc, Nc, rtol=0, atol=1e-12)
        assert general.momentum[0] == pytest.approx(fast.p1, abs=1e-12)
        assert fast.momentum.shape == (1,) and fast.momentum[0] == fast.p1


@pytest.mark.parametrize("base", list(ROBOTS))
@pytest.mark.parametrize("seed", SEEDS)
def test_project_for_k_rows_equals_the_formed_reference(base: str, seed: int) -> None:
    """The k > 1 branch of project() against the reference written with every matrix formed."""
    robot = ROBOTS[base]()
    terms = robot.terms(*random_state(robot, seed))
    state, reference = project(terms), formed_projection(terms, robot.passive)
    assert state.k == robot.k and state.passive == robot.passive
    for name in ("A", "Adot", "A_pinv", "P", "Pdot", "Mbar", "cbar", "J", "Jdot", "Nc"):
        expected = getattr(reference, name)
        scale = max(1.0, float(np.abs(expected).max()))
        np.testing.assert_allclose(
            getattr(state, name), expected, rtol=0, atol=1e-10 * scale, err_msg=name
        )
    np.testing.assert_allclose(state.momentum, reference.momentum, rtol=0, atol=1e-10)
