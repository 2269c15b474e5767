"""Closed loop: the inverse-dynamics tracker with exact realization gives ë + Kd ė + Kp e = 0.

The simulated task error e(t) = x_d − x of the true plant (ABA, RK4, zero-order
hold) is compared with the analytic solution of the linear ODE from e(0) and
ė(0) = ẋ_d(0) (the arm starts at rest). The zero-order hold makes the
deviation first order in the control period, so halving dt halves it.
"""

from __future__ import annotations

import functools
import itertools
from pathlib import Path

import numpy as np
import pytest

from pa_osc import Robot, Scenario, simulate
from pa_osc.core.objectives import JointRangeObjective
from pa_osc.core.qp import QPSettings
from pa_osc.core.tasks import SetPoint, Sinusoid, Task

ROOT = Path(__file__).resolve().parents[2]
KP, KD = 25.0, 6.0  # [1/s²], [1/s]: characteristic roots −3 ± 4i
DTS = (4e-3, 2e-3, 1e-3)  # [s]
DURATION = 2.0  # [s]
LOOSE = 1e6  # [N·m]: limits that never bind


def linear_error(e0: float, de0: float, t: np.ndarray) -> np.ndarray:
    """Solution of ë + KD ė + KP e = 0 with e(0) = e0, ė(0) = de0, by eigen-decomposition."""
    companion = np.array([[0.0, 1.0], [-KP, -KD]])
    roots, vectors = np.linalg.eig(companion)
    weights = np.linalg.solve(vectors, np.array([e0, de0], dtype=complex))
    return np.real(np.exp(np.outer(t, roots)) @ (vectors[0] * weights))


def test_linear_error_solves_the_ode() -> None:
    """The reference solution itself: initial values and the ODE by finite differences."""
    t = np.linspace(0.0, 2.0, 20001)
    e = linear_error(0.3, -0.7, t)
    h = t[1] - t[0]
    de = np.gradient(e, h)
    dde = (e[2:] - 2 * e[1:-1] + e[:-2]) / h**2
    assert e[0] == pytest.approx(0.3, abs=1e-14)
    assert (e[1] - e[0]) / h == pytest.approx(-0.7, abs=1e-3)
    residual = dde + KD * de[1:-1] + KP * e[1:-1]
    assert np.max(np.abs(residual)) < 1e-5


CASES = {
    "pa2_sinusoid": (
        "pa2",
        np.deg2rad([100.0, 50.0, 20.0]),
        Sinusoid(center=[-1.0, -1.5], amplitude=[0.1, 0.2], omega=np.pi),
        None,
    ),
    "pa3_sinusoid": (
        "pa3",
        np.deg2rad([100.0, 50.0, 20.0, 30.0]),
        Sinusoid(center=[-1.5, -2.0], amplitude=[0.1, 0.2], omega=np.pi),
        None,
    ),
    # the null-space term must not disturb the task dynamics
    "pa3_setpoint_joint_range": (
        "pa3",
        np.array([np.pi / 2, np.pi, np.pi / 8, np.pi / 8]),
        SetPoint([1.5, 2.0]),
        JointRangeObjective((0, 2, 3), (-np.pi,) * 3, (np.pi,) * 3, k0=10.0),
    ),
}


@functools.cache
def robot(name: str) -> Robot:
    return Robot.from_config(ROOT / f"configs/robots/{name}.yaml")


def scenario(case: str, dt: float) -> Scenario:
    name, q0, task, secondary = CASES[case]
    arm = robot(name)
    limit = np.full(arm.n - 1, LOOSE)
    return Scenario(
        name=f"closed_loop_{case}",
        robot=arm,
        q0=q0,
        law="id",
        kp=KP,
        kd=KD,
        task=task,
        secondary=secondary,
        qp=QPSettings(mode="exact"),
        torque_limits=(-limit, limit),
        duration=DURATION,
        dt=dt,
    )


def deviation(case: str, dt: float) -> tuple[float, float]:
    """max over t and axes of |e_sim − e_ode|, and max |e_sim| (both [m])."""
    run = simulate(scenario(case, dt))
    task: Task = CASES[case][2]
    assert not np.any(run.saturated), "the loose limits must not bind"
    assert run.max_abs_p1() < 1e-4  # RK4 keeps the momentum; a sanity check only
    e = np.asarray(run.x_des) - np.asarray(run.x)
    de0 = task.reference(0.0).dx  # ė(0) = ẋ_d(0) − J q̇(0), q̇(0) = 0
    worst = 0.0
    for axis in range(2):
        expected = linear_error(e[0, axis], de0[axis], np.asarray(run.t))
        worst = max(worst, float(np.max(np.abs(e[:, axis] - expected))))
    return worst, float(np.max(np.abs(e)))


@pytest.mark.parametrize("case", list(CASES))
def test_tracking_error_obeys_the_linear_ode_to_first_order_in_dt(case: str) -> None:
    results = [deviation(case, dt) for dt in DTS]
    deviations = [d for d, _ in results]
    size = results[-1][1]
    assert size > 0.1, "the case should start well away from the reference"
    # close to the analytic solution: under 0.5 % of the error's size at dt = 1 ms
    assert deviations[-1] < 5e-3 * size, deviations
    # zero-order hold is first order: halving dt roughly halves the deviation
    for coarse, fine in itertools.pairwise(deviations):
        assert 1.6 < coarse / fine < 2.5, deviations


def test_a_box_corner_of_pa2_tracking_is_exact() -> None:
    """At t = 0.141, 0.159, 0.184 s of ``pa2_tracking`` both torques sit at −10 N·m:
    ProxQP alone stopped a few 1e-12 N·m (once 6.5e-5 N·m) inside; polished, u is the
    bound to 1e-12 and the exact box minimizer of the step's own problem."""
    from pa_osc.core.qp import solve_box_qp

    scenario = Scenario.from_yaml(ROOT / "configs/scenarios/pa2_tracking.yaml").with_overrides(
        duration=0.2
    )
    steps: dict[float, object] = {}

    def keep(step) -> None:
        if any(abs(step.t - t) < 1e-9 for t in (0.141, 0.159, 0.184)):
            steps[round(step.t, 3)] = step

    simulate(scenario, on_step=keep)
    assert sorted(steps) == [0.141, 0.159, 0.184]
    for step in steps.values():
        qp = step.qp
        problem = qp.problem
        assert qp.refinement == "polished"
        assert qp.saturated.all()
        np.testing.assert_allclose(step.u, problem.lower, rtol=0, atol=1e-12)
        exact = solve_box_qp(problem.H, problem.g, problem.lower, problem.upper)
        assert exact.converged
        np.testing.assert_allclose(step.u, exact.u, rtol=0, atol=1e-12)
