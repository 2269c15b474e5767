"""The fast law kernels against eqs. 15, 20 and 22 as printed (pa_osc.core.reference_laws).

Random arms N = 3..8 (seeded link parameters), random states and references; the
kernels (``tau_osc`` on a projected state, and ``tau_osc_arrays`` on the control step's
own arrays with Pinocchio's M⁻¹) must agree with the plain formulas through M̄⁻¹ to
1e-12 relative to max(1 N·m, max |τ_osc|).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from pa_osc import Robot, project
from pa_osc.config.robot import CONVENTIONS
from pa_osc.core.controller import OperationalSpaceController
from pa_osc.core.laws import InverseDynamicsLaw, PDLaw
from pa_osc.core.reference_laws import inverse_dynamics_reference, pd_reference
from pa_osc.core.tasks import JointRangeObjective, Reference, SetPoint

from closed_form import ChainParams

SIZES = range(3, 9)
MODES = ("measured", "zero", 0.37)  # the law's momentum: the states have p1 = A q̇ ≠ 0
STATES = 6
TOL = 1e-12
KP = np.array([[40.0, 5.0], [5.0, 25.0]])  # symmetric, not diagonal: catches transposes
KD = np.array([[12.0, -2.0], [-2.0, 7.0]])


@functools.cache
def arm(n: int) -> Robot:
    rng = np.random.default_rng([n, 77])
    params = ChainParams.random(rng, n)
    return Robot.from_config(params.config(CONVENTIONS[n % len(CONVENTIONS)]))


def states(n: int, seed: int):
    """Seeded (q [rad], q̇ [rad/s], reference) with σ_min(J) away from a singularity."""
    rng = np.random.default_rng([seed, n])
    robot = arm(n)
    found = 0
    while found < STATES:
        q = rng.uniform(-np.pi, np.pi, n)
        dq = rng.uniform(-2.0, 2.0, n)
        if project(robot.terms(q, dq)).sigma_min() < 0.05:
            continue  # Λ is ill-conditioned there: round-off, not the formula, would differ
        found += 1
        yield (
            q,
            dq,
            Reference(rng.uniform(-1.5, 1.5, 2), rng.normal(0, 0.5, 2), rng.normal(0, 2, 2)),
        )


def objective(n: int) -> JointRangeObjective:
    joints = tuple(range(0, n, 2))
    return JointRangeObjective(
        joints, tuple(-np.pi + 0.3 * j for j in joints), tuple(np.pi - 0.1 * j for j in joints), 5.0
    )


def scale(tau: np.ndarray) -> float:
    """max(1, max |τ|) in [N·m]: relative error for large torques, absolute for small."""
    return max(1.0, float(np.max(np.abs(tau))))


def step_arrays(robot: Robot, law, q: np.ndarray, dq: np.ndarray):
    """The arrays the control step hands its law, from a controller's own pass."""
    controller = OperationalSpaceController(robot, law, SetPoint(np.zeros(2)))
    controller.torques(0.0, q, dq)
    step = controller.last
    assert step is not None
    return step.arrays


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("momentum", MODES)
def test_pd_kernel_is_eq_15(n: int, momentum: str | float) -> None:
    robot, law = arm(n), PDLaw(KP, KD, momentum=momentum)
    worst = 0.0
    for q, dq, ref in states(n, seed=1):
        state = project(robot.terms(q, dq))
        assert abs(state.p1) > 1e-3  # the modes differ at these states
        expected = pd_reference(state, ref, KP, KD, momentum)
        scale_ = scale(expected)
        for tau in (
            law.tau_osc(state, ref),
            law.tau_osc_arrays(step_arrays(robot, law, q, dq), ref),
        ):
            worst = max(worst, float(np.max(np.abs(tau - expected))) / scale_)
    assert worst <= TOL, f"N = {n}: {worst:.2e}"


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("secondary", [False, True])
@pytest.mark.parametrize("momentum", MODES)
def test_inverse_dynamics_kernel_is_eq_20_and_22(
    n: int, secondary: bool, momentum: str | float
) -> None:
    robot = arm(n)
    h = objective(n) if secondary else None
    kv = 1.5 if secondary else 0.0
    law = InverseDynamicsLaw(KP, KD, secondary=h, kv=kv, momentum=momentum)
    worst = 0.0
    for q, dq, ref in states(n, seed=2):
        state = project(robot.terms(q, dq))
        expected = inverse_dynamics_reference(state, ref, KP, KD, h, kv, momentum)
        scale_ = scale(expected)
        kernels = (law.tau_osc(state, ref), law.tau_osc_arrays(step_arrays(robot, law, q, dq), ref))
        for tau in kernels:
            worst = max(worst, float(np.max(np.abs(tau - expected))) / scale_)
    assert worst <= TOL, f"N = {n}: {worst:.2e}"
    # a reference that differs from the kernel must fail: the test can catch a wrong formula
    wrong = inverse_dynamics_reference(state, ref, KP, KD.T * 1.01, h, kv, momentum)
    assert np.max(np.abs(wrong - kernels[0])) > 1e3 * TOL * scale_
    # ... and so must the reference of another momentum mode
    other = "zero" if momentum != "zero" else "measured"
    wrong = inverse_dynamics_reference(state, ref, KP, KD, h, kv, other)
    assert np.max(np.abs(wrong - kernels[0])) > 1e3 * TOL * scale_


@pytest.mark.parametrize("n", [3, 5])
def test_the_momentum_modes_agree_at_zero_momentum(n: int) -> None:
    """With A q̇ = 0 the three modes and the paper's law are the same to round-off."""
    robot = arm(n)
    for q, dq, ref in states(n, seed=5):
        terms = robot.terms(q, dq)
        dq0 = project(terms).P @ dq  # the admissible part: p1 = 0
        state = project(robot.terms(q, dq0))
        assert abs(state.p1) < 1e-12
        taus = [
            InverseDynamicsLaw(KP, KD, momentum=m).tau_osc(state, ref) for m in (*MODES[:2], 0.0)
        ]
        taus += [PDLaw(KP, KD, momentum=m).tau_osc(state, ref) for m in (*MODES[:2], 0.0)]
        for a, b in ((0, 1), (0, 2), (3, 4), (3, 5)):
            assert np.max(np.abs(taus[a] - taus[b])) <= 1e-11 * scale(taus[a])


@pytest.mark.parametrize("bad", ["true", "Measured", float("nan"), True, None, [0.1]])
def test_a_bad_momentum_mode_is_a_config_error(bad: object) -> None:
    from pa_osc.errors import ConfigError

    for law in (PDLaw, InverseDynamicsLaw):
        with pytest.raises(ConfigError, match=r"'measured'.*'zero'"):
            law(KP, KD, momentum=bad)  # type: ignore[arg-type]
