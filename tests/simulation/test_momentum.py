"""Non-zero momentum p1 = A q̇: the laws with the measured velocity, against the true plant.

docs/mathematics.md, "Non-zero momentum". The closed-loop cases are those of
tests/simulation/test_closed_loop.py, started with p1 ≠ 0 (q̇0 = A⁺ p1): with the measured velocity
the exact-realization tracker still gives ë + Kd ė + Kp e = 0 to first order in the
control period; with the paper's zero-momentum assumption it does not.
"""

from __future__ import annotations

import functools
import itertools
from pathlib import Path

import numpy as np
import pytest

from pa_osc import Robot, Scenario, project, simulate
from pa_osc.core.laws import PDLaw
from pa_osc.core.momentum import assumed_velocity, check_momentum_mode, velocity_with_momentum
from pa_osc.core.qp import QPSettings
from pa_osc.core.tasks import Reference, Sinusoid
from pa_osc.errors import ConfigError

ROOT = Path(__file__).resolve().parents[2]
KP, KD = 25.0, 6.0  # [1/s²], [1/s]: roots −3 ± 4i
DTS = (4e-3, 2e-3, 1e-3)  # [s]
LOOSE = 1e6  # [N·m]
CASES = {
    "pa2": (np.deg2rad([100.0, 50.0, 20.0]), Sinusoid([-1.0, -1.5], [0.1, 0.2], np.pi), 0.05),
    "pa3": (np.deg2rad([100.0, 50.0, 20.0, 30.0]), Sinusoid([-1.5, -2.0], [0.1, 0.2], np.pi), 0.1),
}


@functools.cache
def robot(name: str) -> Robot:
    return Robot.from_config(ROOT / f"configs/robots/{name}.yaml")


def linear_error(e0: float, de0: float, t: np.ndarray) -> np.ndarray:
    """Solution of ë + KD ė + KP e = 0 from e(0), ė(0)."""
    companion = np.array([[0.0, 1.0], [-KP, -KD]])
    roots, vectors = np.linalg.eig(companion)
    weights = np.linalg.solve(vectors, np.array([e0, de0], dtype=complex))
    return np.real(np.exp(np.outer(t, roots)) @ (vectors[0] * weights))


def scenario(name: str, dt: float, law_momentum: str) -> Scenario:
    q0, task, p1 = CASES[name]
    arm = robot(name)
    limit = np.full(arm.n - 1, LOOSE)
    return Scenario(
        name=f"momentum_{name}",
        robot=arm,
        q0=q0,
        momentum=p1,
        law="id",
        law_momentum=law_momentum,
        kp=KP,
        kd=KD,
        task=task,
        qp=QPSettings(mode="exact"),
        torque_limits=(-limit, limit),
        duration=2.0,
        dt=dt,
    )


def deviation(name: str, dt: float, law_momentum: str = "measured") -> tuple[float, float]:
    """max |e_sim − e_ode| and max |e_sim| in [m], ė(0) = ẋ_d(0) − Jx q̇0."""
    case = scenario(name, dt, law_momentum)
    run = simulate(case)
    assert not np.any(run.saturated), "the loose limits must not bind"
    p1 = np.asarray(run.p1)
    assert abs(p1[0] - CASES[name][2]) < 1e-12
    assert np.max(np.abs(p1 - p1[0])) < 1e-4  # RK4 keeps it (a sanity check only)
    terms = case.robot.terms(case.q0, case.dq0)
    de0 = case.task.reference(0.0).dx - np.asarray(terms.Jx) @ case.dq0
    e = np.asarray(run.x_des) - np.asarray(run.x)
    worst = 0.0
    for axis in range(2):
        expected = linear_error(e[0, axis], de0[axis], np.asarray(run.t))
        worst = max(worst, float(np.max(np.abs(e[:, axis] - expected))))
    return worst, float(np.max(np.abs(e)))


@pytest.mark.parametrize("name", list(CASES))
def test_tracking_with_momentum_obeys_the_linear_ode(name: str) -> None:
    results = [deviation(name, dt) for dt in DTS]
    deviations = [d for d, _ in results]
    size = results[-1][1]
    assert size > 0.1
    assert deviations[-1] < 5e-3 * size, deviations  # as at p1 = 0 (test_closed_loop.py)
    for coarse, fine in itertools.pairwise(deviations):
        assert 1.6 < coarse / fine < 2.5, deviations
    # the paper's zero-momentum law does not: its error is not the linear ODE's (pa3 at
    # 1 ms: 6.3e-3 against 1.28e-3 m with the dissipative null-space damping; 7.8e-3
    # against 1.25e-3 m with the plain −k_n q̇ it replaced)
    old, _ = deviation(name, DTS[-1], "zero")
    assert old > 4 * deviations[-1], (old, deviations[-1])


def test_pd_law_damps_the_true_tip_velocity() -> None:
    """τ_osc = Jᵀ(Kp e − Kd ẋ) with ẋ the tip velocity by central differences of x(q)."""
    arm = robot("pa3")
    kp, kd = np.diag([40.0, 25.0]), np.diag([12.0, 7.0])
    rng = np.random.default_rng(3)
    ref = Reference(np.array([1.0, -1.5]), np.zeros(2), np.zeros(2))
    for _ in range(4):
        q, dq = rng.uniform(-np.pi, np.pi, 4), rng.uniform(-2.0, 2.0, 4)
        state = project(arm.terms(q, dq))
        assert abs(state.p1) > 1e-2
        h = 1e-6
        xdot = (arm.terms(q + h * dq, dq).x - arm.terms(q - h * dq, dq).x) / (2 * h)
        expected = state.J.T @ (kp @ (ref.x - state.x) - kd @ xdot)
        tau = PDLaw(kp, kd).tau_osc(state, ref)
        np.testing.assert_allclose(tau, expected, atol=1e-7 * max(1.0, np.max(np.abs(tau))))
        old = PDLaw(kp, kd, momentum="zero").tau_osc(state, ref)
        assert np.max(np.abs(old - expected)) > 1e-3


def test_velocity_with_momentum_and_the_assumed_velocities() -> None:
    arm = robot("pa3")
    q = np.array([0.3, -0.2, 0.8, 0.4])
    M = np.array(arm.terms(q, np.zeros(4)).M)
    dq = np.array([0.1, -0.3, 0.2, 0.5])
    v = velocity_with_momentum(M, dq, 0.2)
    assert M[0] @ v == pytest.approx(0.2, abs=1e-14)
    P = np.array(project(arm.terms(q, v)).P)
    np.testing.assert_allclose(P @ v, P @ dq, atol=1e-14)  # the admissible part is kept
    least = velocity_with_momentum(M, np.zeros(4), 0.2)
    np.testing.assert_allclose(least, M[0] * 0.2 / (M[0] @ M[0]), atol=1e-15)  # A⁺ p1
    np.testing.assert_array_equal(assumed_velocity("measured", v, P, M), v)
    np.testing.assert_allclose(assumed_velocity("zero", v, P, M), P @ v, atol=1e-15)
    np.testing.assert_allclose(assumed_velocity(0.2, v, P, M), v, atol=1e-14)
    assert check_momentum_mode(1) == 1.0 and check_momentum_mode("zero") == "zero"
    with pytest.raises(ConfigError, match="finite momentum"):
        check_momentum_mode("off", "law_momentum")
