"""Identification of the dynamics and friction: the regressor, the base parameters, the
least squares, the refusal of poor excitation and the physical fit, on random chains."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pa_osc import Robot
from pa_osc.config.robot_params import LinkParams
from pa_osc.identification import (
    ExcitationError,
    base_parameters,
    dynamic_parameters,
    fit_links,
    identify,
    link_dynamic_parameters,
    link_parameters,
    regressor,
)
from pa_osc.simulation import Friction
from tests.support.identification_data import random_chain, random_friction

SMOOTHING = 0.02  # [rad/s], the twin's Coulomb smoothing


def _states(robot: Robot, friction: Friction, samples: int, seed: int) -> dict[str, np.ndarray]:
    """Random states and motor torques; q̈ from the plant's forward dynamics (ABA with
    friction), so the passive joint's torque is zero as on the rig."""
    rng = np.random.default_rng(seed)
    n, model = robot.n, robot.model
    data = model.createData()
    q = rng.uniform(-np.pi, np.pi, (samples, n))
    dq = rng.normal(0.0, 2.0, (samples, n))
    u = rng.normal(0.0, 0.5, (samples, n - 1))
    tau = np.hstack([np.zeros((samples, 1)), u])
    ddq = np.array(
        [pin.aba(model, data, q[k], dq[k], tau[k] - friction.torque(dq[k])) for k in range(samples)]
    )
    return {"q": q, "dq": dq, "ddq": ddq, "tau": tau}


def _truth(robot: Robot, friction: Friction) -> np.ndarray:
    return dynamic_parameters(robot.model, friction.viscous, friction.coulomb)


@given(n=st.integers(3, 6), seed=st.integers(0, 2**31 - 1))
def test_noise_free_data_give_the_base_parameters_and_friction_to_1e_6(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    robot = Robot.from_config(random_chain(n, rng))
    friction = random_friction(n, rng, SMOOTHING)
    s = _states(robot, friction, 40 * n, seed)
    result = identify(robot.model, s["q"], s["dq"], s["ddq"], s["tau"], smoothing=SMOOTHING)
    truth = result.base.of(_truth(robot, friction))
    assert result.base.rank == (3 * n - 2) + 2 * n  # closed form for a planar horizontal chain
    nonzero = truth != 0
    assert np.max(np.abs(result.errors(truth)[nonzero])) < 1e-6
    # the zero ones (m·c_y: COMs on the links' axes) to 1e-6 of the largest of their kind
    assert np.max(np.abs(result.estimate[~nonzero])) < 1e-6 * np.max(np.abs(truth))
    np.testing.assert_allclose(result.viscous, friction.viscous, rtol=1e-6)
    np.testing.assert_allclose(result.coulomb, friction.coulomb, rtol=1e-6)
    assert np.all(result.residual_rms < 1e-9)


def test_the_regressor_times_the_parameters_is_the_inverse_dynamics_with_friction() -> None:
    rng = np.random.default_rng(7)
    robot = Robot.from_config(random_chain(4, rng))
    friction = random_friction(4, rng, SMOOTHING)
    data = robot.model.createData()
    q, dq, ddq = (rng.normal(0, 2, (5, 4)) for _ in range(3))
    W = regressor(robot.model, q, dq, ddq, smoothing=SMOOTHING)
    expected = [
        pin.rnea(robot.model, data, *state) + friction.torque(state[1])
        for state in zip(q, dq, ddq, strict=True)
    ]
    np.testing.assert_allclose(W @ _truth(robot, friction), np.concatenate(expected), atol=1e-12)


def test_the_base_map_reproduces_the_torques_of_any_parameters() -> None:
    """W θ = W_b K θ for arbitrary (not just physical) θ at fresh states."""
    rng = np.random.default_rng(3)
    robot = Robot.from_config(random_chain(5, rng))
    base = base_parameters(robot.model, smoothing=SMOOTHING)
    W = regressor(robot.model, *(rng.normal(0, 2, (20, 5)) for _ in range(3)), smoothing=SMOOTHING)
    theta = rng.normal(0, 1, W.shape[1])
    np.testing.assert_allclose(base.columns(W) @ base.of(theta), W @ theta, atol=1e-9)
    # the lumping of distal masses into I_zz of link 1: L1² (m_2 + ... + m_5)
    first = base.expressions()[0]
    assert first.startswith("Izz_1") and f"{robot.link_lengths()[0] ** 2:.4g} m_2" in first


def test_the_passive_joint_row_identifies_link_1_and_its_friction() -> None:
    rng = np.random.default_rng(11)
    robot = Robot.from_config(random_chain(3, rng))
    friction = random_friction(3, rng, SMOOTHING)
    s = _states(robot, friction, 120, 5)
    base = base_parameters(robot.model, smoothing=SMOOTHING)
    Wb = base.columns(regressor(robot.model, s["q"], s["dq"], s["ddq"], smoothing=SMOOTHING))
    active_rows = Wb.reshape(-1, 3, base.rank)[:, 1:].reshape(-1, base.rank)
    # without the passive joint's rows the base regressor loses rank: I_zz of link 1 with
    # the distal masses lumped in and the friction of joint 1 appear in row 1 only
    assert np.linalg.matrix_rank(active_rows) == base.rank - 3
    only_there = [base.names()[k] for k in range(base.rank) if not active_rows[:, k].any()]
    assert only_there == ["Izz_1R", "fv_1", "fc_1"]
    result = identify(robot.model, s["q"], s["dq"], s["ddq"], s["tau"], smoothing=SMOOTHING)
    truth = result.base.of(_truth(robot, friction))
    assert s["tau"][:, 0].tolist() == [0.0] * 120  # the row carries no measured torque
    for name in only_there:
        k = result.names.index(name)
        assert result.estimate[k] == pytest.approx(truth[k], rel=1e-6)


def test_a_poorly_excited_log_is_refused_with_the_condition_number() -> None:
    """Only joint 3 moves, at one frequency: the regressor cannot separate the parameters."""
    robot = Robot.from_config(random_chain(3, np.random.default_rng(2)))
    t = np.linspace(0.0, 2.0, 400)
    q = np.zeros((t.size, 3))
    q[:, 2] = 0.01 * np.sin(2 * np.pi * t)
    dq = np.gradient(q, t, axis=0)
    ddq = np.gradient(dq, t, axis=0)
    tau = np.zeros_like(q)
    tau[:, 2] = 1e-3 * ddq[:, 2]
    with pytest.raises(ExcitationError) as info:
        identify(robot.model, q, dq, ddq, tau, smoothing=SMOOTHING)
    message = str(info.value)
    assert "condition number is infinite" in message and "excitation" in message
    assert "larger amplitudes" in message and "more frequencies" in message


def test_a_finite_but_large_condition_number_is_named_and_the_threshold_is_a_choice() -> None:
    """Every velocity stays near 0.5 rad/s: the viscous and Coulomb columns of a joint are
    nearly proportional (condition number ≈ 1.4e4 at a spread of 1e-4 rad/s)."""
    rng = np.random.default_rng(4)
    robot = Robot.from_config(random_chain(3, rng))
    friction = random_friction(3, rng, SMOOTHING)
    s = _states(robot, friction, 60, 1)
    s["dq"] = 0.5 + 1e-4 * rng.normal(0.0, 1.0, s["dq"].shape)
    data = robot.model.createData()
    s["ddq"] = np.array(
        [
            pin.aba(robot.model, data, q, v, t - friction.torque(v))
            for q, v, t in zip(s["q"], s["dq"], s["tau"], strict=True)
        ]
    )
    with pytest.raises(ExcitationError) as info:
        identify(robot.model, **s, smoothing=SMOOTHING)
    condition = info.value.condition
    assert 1e3 < condition < np.inf
    assert f"condition number is {condition:.3g}, above 1000" in str(info.value)
    # a caller that accepts it gets the fit, with the same kind of number reported
    result = identify(robot.model, **s, smoothing=SMOOTHING, max_condition=10 * condition)
    assert result.condition > 1e3


@pytest.mark.parametrize("convention", ["standard", "y_cw", "y_ccw"])
def test_link_parameters_are_the_urdf_templates(convention: str) -> None:
    config = random_chain(4, np.random.default_rng(9))
    config = dataclasses.replace(config, convention=convention)
    robot = Robot.from_config(config)
    np.testing.assert_allclose(
        link_parameters(config.links), link_dynamic_parameters(robot.model), atol=1e-15
    )


def _perturbed(links: tuple[LinkParams, ...], rng: np.random.Generator, spread: float):
    return tuple(
        LinkParams(
            mass=lk.mass * rng.uniform(1 - spread, 1 + spread),
            length=lk.length,
            com=min(lk.com * rng.uniform(1 - spread, 1 + spread), lk.length),
            inertia=lk.inertia * rng.uniform(1 - spread, 1 + spread),
        )
        for lk in links
    )


@given(n=st.integers(3, 6), seed=st.integers(0, 2**31 - 1))
def test_the_physical_fit_is_physical_and_matches_the_base_parameters(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    prior = random_chain(n, rng)
    true_links = _perturbed(prior.links, rng, 0.2)
    base = base_parameters(Robot.from_config(prior).model)
    beta = base.of(np.concatenate([link_parameters(true_links), np.zeros(2 * n)]))
    fit = fit_links(base, beta, prior.links)
    for link, start in zip(fit.links, prior.links, strict=True):
        assert link.mass > 0 and link.inertia > 0
        assert link.length == start.length
        assert 0.5 * start.mass <= link.mass <= 1.5 * start.mass
    assert fit.max_mismatch < 1e-6
    assert not fit.at_bound


def test_a_truth_beyond_the_bounds_is_reported_as_a_mismatch() -> None:
    rng = np.random.default_rng(1)
    prior = random_chain(3, rng)
    heavy = tuple(
        dataclasses.replace(lk, mass=3 * lk.mass, inertia=3 * lk.inertia) for lk in prior.links
    )
    base = base_parameters(Robot.from_config(prior).model)
    beta = base.of(np.concatenate([link_parameters(heavy), np.zeros(6)]))
    fit = fit_links(base, beta, prior.links, bound=0.5)
    assert fit.max_mismatch > 0.1
    assert "mass_3" in fit.at_bound
    assert all(
        lk.mass <= 1.5 * p.mass * (1 + 1e-12) for lk, p in zip(fit.links, prior.links, strict=True)
    )


def test_an_off_axis_com_is_identified_and_fitted() -> None:
    """COMs beside the axis (and behind the joint): the planar regressor's base parameters
    (3 N − 2 inertial: I_zz about each joint lumped, m·c_x + L·(distal masses) and m·c_y of
    links 2..N) hold m·c_y ≠ 0, identified to 1e-6; the physical fit, started from an
    on-axis estimate, matches them through c_y."""
    n = 4
    rng = np.random.default_rng(22)
    config = random_chain(n, rng, off_axis=True)
    robot = Robot.from_config(config)
    np.testing.assert_allclose(
        link_parameters(config.links), link_dynamic_parameters(robot.model), atol=1e-15
    )
    friction = random_friction(n, rng, SMOOTHING)
    s = _states(robot, friction, 40 * n, 3)
    result = identify(robot.model, s["q"], s["dq"], s["ddq"], s["tau"], smoothing=SMOOTHING)
    assert result.base.rank == (3 * n - 2) + 2 * n  # unchanged by the offsets
    truth = result.base.of(_truth(robot, friction))
    assert np.all(truth != 0)  # no m·c_y is zero now
    assert np.max(np.abs(result.errors(truth))) < 1e-6
    on_axis = tuple(dataclasses.replace(lk, com_y=0.0) for lk in config.links)
    fit = fit_links(result.base, result.estimate, on_axis)
    assert fit.max_mismatch < 1e-6 and not fit.at_bound
    assert max(abs(lk.com_y) for lk in fit.links[1:]) > 0.01
    # the first moments beside the axis of links 2..N are the truth's, each a base parameter
    for link, true in zip(fit.links[1:], config.links[1:], strict=True):
        assert link.mass * link.com_y == pytest.approx(true.mass * true.com_y, rel=1e-5)
