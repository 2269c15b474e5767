"""Property-based tests (hypothesis) of the control core on arms and states nobody tuned for.

Arms: N = 3…8 links with masses, lengths, centres of mass and inertias drawn in the
ranges of :data:`pa_osc.tools.campaign.RANGES` (the random campaign's). States: joint
angles in [−π, π], joint speeds |q̇ᵢ| ≤ :data:`MAX_SPEED`, and near-singular postures
(every active joint within 1e-6 rad of 0 or π: the arm stretched or folded, J
rank-deficient). Properties:

* the controller never raises on finite input, for both laws and both QP modes;
* u lies within its limits;
* ‖τ_osc‖ of the ID law is within its stated bound
  (:meth:`~pa_osc.core.laws.InverseDynamicsLaw.tau_bound`: ‖J‖ (2/μ₀)(‖f‖ + …) + ‖τ0‖);
* along the constrained closed loop of the ID law (P τ_osc realized, Λ exact), the
  self-motion's kinetic energy decays at 2 k_n (no runaway of redundant arms);
* in exact mode with loose limits, a random well-conditioned set-point (the campaign's
  draw: σ_min(J) ≥ 0.05 × reach at the start and the target posture, every joint ≤ 0.4
  rad away) is reached to < 1e-6 m within :data:`SETTLE_TIME` without running away
  (‖e‖ never above its start by more than the campaign's RUNAWAY_MARGIN, |q̇| below its
  RUNAWAY_SPEED), and the plant's momentum p1 stays below 1e-8 kg·m²/s.

Profiles (registered in ``tests/conftest.py``):

* ``ci`` (the default): derandomized, a fixed number of examples per property (the
  file runs in well under a minute);
* ``long``: ``pytest tests/core/test_properties.py --hypothesis-profile=long``: 20× more
  examples, still derandomized (reproducible), no deadline.

Closed-loop examples cost a few seconds each, so their property uses a fifth of the
profile's examples. Known open counterexamples: with 30 examples (6 closed-loop) the
set-point property finds arms that do not converge (a final ‖e‖ of 0.42 m, p1 drifting
1.7e-6 kg·m²/s): the random campaign's 5 % (``pa-osc campaign``); the "ci" draw does
not reach them, the "long" profile does.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pa_osc import Robot, Scenario, project
from pa_osc.core.laws import InverseDynamicsLaw
from pa_osc.core.qp import QPSettings
from pa_osc.core.tasks import Reference, SetPoint
from pa_osc.simulation import simulate
from pa_osc.tools.campaign import (
    CONVERGED,
    LOOSE_LIMIT,
    MAX_OFFSET,
    MIN_SIGMA,
    RANGES,
    RUNAWAY_MARGIN,
    RUNAWAY_SPEED,
    LinkDraw,
    make_robot,
    sigma_at,
)
from tests.core.test_null_space_damping import energy_rate

MAX_SPEED = 10.0
"""Largest |q̇ᵢ| [rad/s] of the drawn states."""
SETTLE_TIME = 4.0
"""Time [s] within which a well-conditioned set-point is reached to 1e-6 m (Kp = 100, Kd = 20)."""
P1_BOUND = 1e-8
"""Largest |p1 − p1(0)| [kg·m²/s] over a closed-loop run."""
LIMITS = (10.0, LOOSE_LIMIT)  # [N·m]: the paper's and the campaign's loose ones
NEAR_SINGULAR = 1e-6  # [rad]


def _range(name: str) -> st.SearchStrategy[float]:
    low, high = RANGES[name]
    return st.floats(low, high, allow_nan=False, allow_infinity=False)


@functools.cache
def _robot(links: tuple[LinkDraw, ...], torque_limit: float) -> Robot:
    return make_robot(links, torque_limit)


@st.composite
def arms(draw: st.DrawFn, torque_limit: float | None = None) -> Robot:
    """An N = 3…8 arm with parameters in RANGES (and a torque limit from LIMITS)."""
    n = draw(st.integers(3, 8))
    link = st.tuples(_range("mass"), _range("length"), _range("com"), _range("inertia"))
    links = tuple(draw(st.lists(link, min_size=n, max_size=n)))
    limit = torque_limit if torque_limit is not None else draw(st.sampled_from(LIMITS))
    return _robot(links, limit)


@st.composite
def states(draw: st.DrawFn, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(q, q̇): random, or near-singular (active joints ≈ 0 or π)."""
    angle = st.floats(-math.pi, math.pi, allow_nan=False)
    q = np.array(draw(st.lists(angle, min_size=n, max_size=n)))
    if draw(st.booleans()):
        bends = draw(st.lists(st.sampled_from((0.0, math.pi)), min_size=n - 1, max_size=n - 1))
        nudge = st.floats(-NEAR_SINGULAR, NEAR_SINGULAR, allow_nan=False)
        q[1:] = np.array(bends) + np.array(draw(st.lists(nudge, min_size=n - 1, max_size=n - 1)))
    speed = st.floats(-MAX_SPEED, MAX_SPEED, allow_nan=False)
    dq = np.array(draw(st.lists(speed, min_size=n, max_size=n)))
    return q, dq


def _scenario(robot: Robot, q0: np.ndarray, target: np.ndarray, law: str, mode: str) -> Scenario:
    gains = (100.0, 20.0) if law == "id" else (50.0, 50.0)
    return Scenario(
        name="property",
        robot=robot,
        q0=q0,
        law=law,
        kp=gains[0] * np.eye(2),
        kd=gains[1] * np.eye(2),
        task=SetPoint(target),
        duration=SETTLE_TIME,
        dt=1e-3,
        qp=QPSettings(mode=mode),
    )


@st.composite
def control_cases(draw: st.DrawFn) -> tuple[Scenario, np.ndarray, np.ndarray]:
    """A scenario (random law, mode and target) and a state to run one step at."""
    robot = draw(arms())
    q, dq = draw(states(robot.n))
    target_posture = np.array(
        draw(st.lists(st.floats(-math.pi, math.pi), min_size=robot.n, max_size=robot.n))
    )
    law = draw(st.sampled_from(("pd", "id")))
    mode = draw(st.sampled_from(("paper", "exact")))
    scenario = _scenario(robot, q, robot.ee_position(target_posture), law, mode)
    return scenario, q, dq


@given(control_cases(), st.floats(0.0, 10.0))
def test_the_controller_answers_within_the_limits_for_any_finite_state(case, t) -> None:
    scenario, q, dq = case
    controller = scenario.make_controller()
    step = controller.step(t, q, dq)  # never raises on finite input
    lower, upper = scenario.torque_limits
    assert np.all(np.isfinite(step.u)) and np.all(np.isfinite(step.tau_osc))
    slack = 1e-12 * np.maximum(1.0, np.abs(upper))
    assert np.all(step.u >= lower - slack) and np.all(step.u <= upper + slack)
    u = controller.torques(t, q, dq)  # the lean step: the same answer
    np.testing.assert_allclose(u, step.u, rtol=1e-9, atol=1e-9 * float(np.max(upper)))


@given(control_cases(), st.floats(0.0, 10.0))
def test_tau_osc_of_the_id_law_is_within_its_stated_bound(case, t) -> None:
    scenario, q, dq = case
    scenario = scenario.with_overrides(law="id")
    controller = scenario.make_controller()
    step = controller.step(t, q, dq)
    bound = controller.law.tau_bound(step.state, scenario.task.reference(t))
    assert math.isfinite(bound)
    assert float(np.linalg.norm(step.tau_osc)) <= bound * (1 + 1e-9) + 1e-9


@st.composite
def setpoint_runs(draw: st.DrawFn) -> Scenario:
    """The campaign's draw: a well-conditioned start at rest and a nearby set-point."""
    robot = draw(arms(torque_limit=LOOSE_LIMIT))
    n = robot.n
    q0 = np.array(draw(st.lists(st.floats(-math.pi, math.pi), min_size=n, max_size=n)))
    offset = st.floats(-MAX_OFFSET, MAX_OFFSET)
    q_target = q0 + np.array(draw(st.lists(offset, min_size=n, max_size=n)))
    reach = robot.reach()[1]
    assume(min(sigma_at(robot, q0), sigma_at(robot, q_target)) >= MIN_SIGMA * reach)
    return _scenario(robot, q0, robot.ee_position(q_target), "id", "exact")


@settings(max_examples=max(1, settings().max_examples // 5))
@given(setpoint_runs())
def test_a_well_conditioned_setpoint_is_reached_with_p1_kept(scenario: Scenario) -> None:
    rollout = simulate(scenario)
    assert "error" not in rollout.meta
    # no runaway: never farther than the start (+ the campaign's margin), never spinning
    assert float(np.max(rollout.err)) <= float(rollout.err[0]) + RUNAWAY_MARGIN
    assert float(np.max(np.abs(rollout.dq))) <= RUNAWAY_SPEED
    assert rollout.final_error() < CONVERGED
    assert float(np.max(np.abs(rollout.p1 - rollout.p1[0]))) < P1_BOUND
    assert rollout.meta["p1_drift_max"] < P1_BOUND


@given(arms(), st.data())
def test_the_self_motion_energy_decays_at_twice_k_n(robot: Robot, data: st.DataObject) -> None:
    """The no-runaway guarantee of the ID law's null-space damping: along the constrained
    closed loop (P τ_osc realized, Λ exact) the self-motion's kinetic energy
    E_n = ½ q̇ᵀ (M̄ − JᵀΛJ) q̇ obeys Ė_n = −2 k_n E_n, whatever the task, the reference
    and the speed (docs/mathematics.md, "Null-space damping")."""
    n = robot.n
    assume(n >= 4)
    q, dq = data.draw(states(n))
    state = project(robot.terms(q, np.zeros(n)))
    assume(state.sigma_min() >= 0.05)  # Λ exact, far from the truncation
    dq = state.P @ dq  # admissible: p1 = 0
    x = robot.ee_position(q)
    vector = st.lists(st.floats(-5.0, 5.0), min_size=2, max_size=2).map(np.array)
    ref = Reference(x + data.draw(vector), data.draw(vector), 10 * data.draw(vector))
    k_n = data.draw(st.floats(1.0, 50.0))
    law = InverseDynamicsLaw(
        100.0 * np.eye(2), 20.0 * np.eye(2), null_space_damping=k_n, null_space_form="dissipative"
    )
    energy, rate = energy_rate(robot, law, q, dq, ref)
    kinetic = 0.5 * float(dq @ robot.terms(q, dq).M @ dq)
    assert rate == pytest.approx(-2 * k_n * energy, abs=1e-5 * k_n * max(kinetic, 1e-6))


@pytest.mark.parametrize("name", ["ci", "long"])
def test_the_profiles_are_derandomized(name: str) -> None:
    profile = settings.get_profile(name)
    assert profile.derandomize and profile.database is None
    assert settings.get_profile("long").max_examples > settings.get_profile("ci").max_examples
