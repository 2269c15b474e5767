"""Honest integration: p1 and the energy balance watched per period, ``substeps: auto``.

The balances are checked against independent numbers (Pinocchio's kinetic energy, the
first row of M from a fresh ``crba``), and the automatic substeps against fixed ones.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from pa_osc import Robot, Scenario
from pa_osc.errors import ConfigError
from pa_osc.simulation import (
    AUTO,
    Friction,
    IntegrationWarning,
    Integrator,
    Plant,
    simulate,
)
from pa_osc.simulation.integration import P1_DRIFT_BOUND, P1_PERIOD_TOL
from pa_osc.tools.campaign import RANGES, make_robot

DT = 0.01  # [s]: a long period, so that one RK4 step cannot follow the fast state
State = tuple[Robot, np.ndarray, np.ndarray, np.ndarray]


@pytest.fixture(scope="module")
def fast_state(uniform_robot: Callable[..., Robot]) -> State:
    """A 4-link arm spinning at up to 15 rad/s under a few N·m."""
    rng = np.random.default_rng(1)
    robot = uniform_robot(4)
    return robot, rng.uniform(-3, 3, 4), rng.uniform(-15, 15, 4), rng.uniform(-5, 5, 3)


def p1_of(robot: Robot, q: np.ndarray, dq: np.ndarray) -> float:
    return float(pin.crba(robot.model, robot.model.createData(), q)[0] @ dq)


def energy_of(robot: Robot, q: np.ndarray, dq: np.ndarray) -> float:
    return float(pin.computeKineticEnergy(robot.model, robot.model.createData(), q, dq))


def test_one_rk4_step_cannot_follow_a_fast_period_and_auto_subdivides_it(fast_state: State) -> None:
    robot, q, dq, u = fast_state
    fixed = Integrator(Plant(robot), DT, 1, q, dq)
    q1, dq1 = fixed.advance(q, dq, u, 0.0)
    assert abs(p1_of(robot, q1, dq1) - p1_of(robot, q, dq)) > 1e3 * P1_PERIOD_TOL
    assert fixed.report().max_p1_drift == pytest.approx(
        abs(p1_of(robot, q1, dq1) - p1_of(robot, q, dq)), rel=1e-9
    )
    auto = Integrator(Plant(robot), DT, AUTO, q, dq)
    q2, dq2 = auto.advance(q, dq, u, 0.0)
    assert auto.last_substeps > 1 and auto.report().redone > 0
    assert abs(p1_of(robot, q2, dq2) - p1_of(robot, q, dq)) <= P1_PERIOD_TOL


def test_the_energy_balance_is_u_times_the_active_displacement(fast_state: State) -> None:
    robot, q, dq, u = fast_state
    for substeps, bound in ((1, None), (AUTO, 1e-12)):
        integrator = Integrator(Plant(robot), DT, substeps, q, dq)
        q1, dq1 = integrator.advance(q, dq, u, 0.0)
        residual = energy_of(robot, q1, dq1) - energy_of(robot, q, dq) - u @ (q1[1:] - q[1:])
        report = integrator.report()
        assert report.max_energy_residual == pytest.approx(abs(residual), abs=1e-13)
        if bound is None:
            assert abs(residual) > 1e-9  # one RK4 step at 10 ms is visibly wrong
        else:
            assert abs(residual) < bound


def test_with_friction_the_impulse_on_the_passive_joint_is_added_back(fast_state: State) -> None:
    robot, q, dq, u = fast_state
    integrator = Integrator(Plant(robot, Friction(viscous=0.5, coulomb=0.2)), 1e-3, AUTO, q, dq)
    q1, dq1 = q, dq
    for k in range(300):
        q1, dq1 = integrator.advance(q1, dq1, u, k * 1e-3)
    report = integrator.report()
    assert abs(p1_of(robot, q1, dq1) - p1_of(robot, q, dq)) > 1e-3  # friction moved p1
    assert report.max_p1_drift < 1e-9  # ... by exactly its impulse
    assert report.max_energy_residual < 1e-8  # dissipation by quadrature, approximately


def test_auto_relaxes_back_to_one_substep_at_rest(uniform_robot: Callable[..., Robot]) -> None:
    robot = uniform_robot(3)
    q = np.array([0.3, 0.5, -0.4])
    integrator = Integrator(Plant(robot), 1e-3, AUTO, q, np.zeros(3))
    integrator.substeps = 16  # as after a fast passage
    state = (q, np.zeros(3))
    for k in range(5):
        state = integrator.advance(*state, np.zeros(2), k * 1e-3)
    assert integrator.last_substeps == 1


def test_simulate_records_substeps_and_the_integrators_report(
    reference_scenario: Callable[[str], Scenario],
) -> None:
    scenario = reference_scenario("pa2_tracking").with_overrides(duration=0.5)
    assert scenario.substeps == AUTO
    rollout = simulate(scenario)
    used = rollout.extra["substeps"]
    assert used.shape == (len(rollout),)
    assert np.all(used[:-1] >= 1) and used[-1] == 0  # the last row starts no period
    assert rollout.meta["substeps_max"] == int(used.max())
    assert rollout.meta["substeps_mean"] == pytest.approx(float(used[:-1].mean()))
    drift = float(np.max(np.abs(rollout.p1 - rollout.p1[0])))  # the controller's p1
    assert rollout.meta["p1_drift_max"] == pytest.approx(drift, abs=1e-13)
    assert rollout.meta["p1_drift_max"] < 1e-9
    assert rollout.meta["energy_residual_max"] < 1e-8


def test_a_run_that_drifts_past_the_bound_warns_with_t_and_the_value(
    reference_scenario: Callable[[str], Scenario],
) -> None:
    coarse = reference_scenario("pa2_tracking").with_overrides(dt=0.02, duration=1.0)
    with pytest.warns(IntegrationWarning) as caught:
        rollout = simulate(coarse.with_overrides(substeps=1))
    drift = rollout.meta["p1_drift_max"]
    assert drift > P1_DRIFT_BOUND
    text = str(caught[0].message)
    assert f"{drift:.3g} kg·m²/s" in text
    assert f"t = {rollout.meta['p1_drift_max_t']:.4f} s" in text and "substeps: auto" in text
    with warnings.catch_warnings():
        warnings.simplefilter("error", IntegrationWarning)
        honest = simulate(coarse)  # substeps: auto
    assert honest.meta["p1_drift_max"] < 1e-9


@pytest.mark.parametrize("value", ["auto", "AUTO", " Auto "])
def test_substeps_auto_is_accepted(
    value: str, reference_scenario: Callable[[str], Scenario]
) -> None:
    scenario = reference_scenario("pa2_stabilization").with_overrides(substeps=value)
    assert scenario.substeps == AUTO


def test_a_substeps_word_other_than_auto_names_auto(
    reference_scenario: Callable[[str], Scenario],
) -> None:
    with pytest.raises(ConfigError, match="substeps") as raised:
        reference_scenario("pa2_stabilization").with_overrides(substeps="many")
    assert "auto" in str(raised.value) and "whole number" in str(raised.value)


def test_a_fixed_substep_count_is_kept(reference_scenario: Callable[[str], Scenario]) -> None:
    scenario = reference_scenario("pa2_stabilization").with_overrides(duration=0.01, substeps=3)
    rollout = simulate(scenario)
    assert set(rollout.extra["substeps"][:-1].tolist()) == {3}


def test_a_sweep_may_fix_substeps_to_auto() -> None:
    from pa_osc.config.sweep_axes import fixed_value

    assert fixed_value("substeps", "auto", "overrides.substeps") == AUTO
    assert fixed_value("substeps", 4, "overrides.substeps") == 4
    with pytest.raises(ConfigError, match=r"overrides\.substeps"):
        fixed_value("substeps", "fast", "overrides.substeps")


@pytest.mark.parametrize("substeps", [1, 3])
def test_the_pa2_rk4_on_floats_is_the_general_rk4(substeps: int) -> None:
    """The PA²'s written-out RK4 against a plain one on Plant.acceleration (the same
    stages and weights), at random states and torques, to round-off."""
    rng = np.random.default_rng(substeps)
    for seed in range(20):
        links = [tuple(rng.uniform(*RANGES[name]) for name in RANGES) for _ in range(3)]
        plant = Plant(make_robot(links, 10.0))
        q, dq, u = rng.uniform(-3, 3, 3), rng.uniform(-5, 5, 3), rng.uniform(-5, 5, 2)
        h = 1e-3 / substeps
        qr, vr = q.copy(), dq.copy()
        for _ in range(substeps):
            k1q, k1v = vr, plant.acceleration(qr, vr, u)
            k2q, k2v = vr + h / 2 * k1v, plant.acceleration(qr + h / 2 * k1q, vr + h / 2 * k1v, u)
            k3q, k3v = vr + h / 2 * k2v, plant.acceleration(qr + h / 2 * k2q, vr + h / 2 * k2v, u)
            k4q, k4v = vr + h * k3v, plant.acceleration(qr + h * k3q, vr + h * k3v, u)
            qr = qr + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            vr = vr + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        q1, dq1, impulse, dissipated = plant.integrate(q, dq, u, 1e-3, substeps)
        np.testing.assert_allclose(q1, qr, rtol=1e-14, atol=1e-14, err_msg=str(seed))
        np.testing.assert_allclose(dq1, vr, rtol=1e-13, atol=1e-12, err_msg=str(seed))
        assert impulse == dissipated == 0.0
        M = pin.crba(plant.robot.model, plant.robot.model.createData(), q)
        p1, energy, scale = plant.balance(q, dq)  # written out for a PA²
        assert p1 == pytest.approx(float(M[0] @ dq), rel=1e-14, abs=1e-15)
        assert energy == pytest.approx(0.5 * float(dq @ M @ dq), rel=1e-14)
        assert scale == pytest.approx(float(np.abs(M[0] * dq).sum()), rel=1e-14)
        np.testing.assert_array_equal(
            plant.mass_matrix(q), pin.crba(plant.robot.model, plant.robot.model.createData(), q)
        )
