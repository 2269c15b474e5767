"""The dissipative null-space damping: the self-motion's kinetic energy decays at 2 k_n
along the constrained closed loop, whatever the task does (docs/mathematics.md,
"Null-space damping")."""

from __future__ import annotations

import numpy as np
import pytest

from pa_osc import project
from pa_osc.core.laws import InverseDynamicsLaw
from pa_osc.core.null_space_damping import self_motion_energy
from pa_osc.core.step_work import StepArrays
from pa_osc.core.tasks import Reference
from pa_osc.tools.campaign import make_robot

KP, KD = 100.0 * np.eye(2), 20.0 * np.eye(2)
EPS = 1e-6  # [s], the central difference along the closed loop


def random_arm(rng: np.random.Generator, n: int):
    links = [
        (
            rng.uniform(0.2, 5.0),
            rng.uniform(0.3, 1.5),
            rng.uniform(0.1, 0.9),
            rng.uniform(0.03, 0.17),
        )
        for _ in range(n)
    ]
    return make_robot(links)


def energy_reference(state) -> float:
    """½ q̇ᵀ (M̄ − Jᵀ Λ J) q̇ with M̄⁻¹ and Λ formed plainly (independent of the module)."""
    J, Mbar, dq = state.J, state.Mbar, state.terms.dq
    Lambda = np.linalg.inv(J @ np.linalg.solve(Mbar, J.T))
    return float(0.5 * dq @ (Mbar - J.T @ Lambda @ J) @ dq)


def closed_loop(arm, law, q, dq, ref):
    """q̈ of the constrained dynamics with P τ_osc realized: M̄ q̈ = P τ − c̄."""
    state = project(arm.terms(q, dq))
    tau = law.tau_osc(state, ref)
    return state, np.linalg.solve(state.Mbar, state.P @ tau - state.cbar)


def energy_rate(arm, law, q, dq, ref) -> tuple[float, float]:
    """(E_n, dE_n/dt) along the closed loop, the rate by a central difference."""
    state, ddq = closed_loop(arm, law, q, dq, ref)
    values = []
    for sign in (1.0, -1.0):
        moved = project(arm.terms(q + sign * EPS * dq, dq + sign * EPS * ddq))
        values.append(energy_reference(moved))
    return energy_reference(state), (values[0] - values[1]) / (2 * EPS)


@pytest.mark.parametrize("n", [4, 5, 7])
def test_the_self_motion_energy_decays_at_twice_k_n_whatever_the_task_does(n: int) -> None:
    rng = np.random.default_rng([22, n])
    k_n = 20.0
    damped = InverseDynamicsLaw(KP, KD, null_space_damping=k_n, null_space_form="dissipative")
    for _ in range(4):
        arm = random_arm(rng, n)
        q = rng.uniform(-np.pi, np.pi, n)
        P = project(arm.terms(q, np.zeros(n))).P
        dq = P @ rng.normal(0.0, 10.0, n)  # fast, admissible (p1 = 0), task and self-motion
        x = arm.ee_position(q)
        ref = Reference(x + rng.normal(0, 1.0, 2), rng.normal(0, 2.0, 2), rng.normal(0, 5.0, 2))
        state = project(arm.terms(q, dq))
        if state.sigma_min() < 0.05:
            continue  # Λ exact (not truncated) is the claim's premise
        energy, rate = energy_rate(arm, damped, q, dq, ref)
        assert energy > 1e-3
        # the module's E_n is the plain one
        arrays = StepArrays.of_state(state, minverse=True)
        assert self_motion_energy(arrays) == pytest.approx(energy, rel=1e-9)
        assert rate == pytest.approx(-2 * k_n * energy, rel=1e-5, abs=1e-6 * energy)
        # the plain damping q̈0 = −k_n q̇ would give −2 k_n E_n + ½ q̇ᵀ Ḃ q̇: here the task
        # feeds the self-motion at a rate that is not small against the damping
        assert abs(pumping(arm, q, dq)) > 1e-2 * k_n * energy


def pumping(arm, q, dq) -> float:
    """½ q̇ᵀ Ḃ q̇ (B = M̄ − JᵀΛJ depends on q alone), by a central difference along q̇."""
    values = [energy_reference(project(arm.terms(q + s * EPS * dq, dq))) for s in (1.0, -1.0)]
    return (values[0] - values[1]) / (2 * EPS)


def test_the_campaigns_runaway_converges() -> None:
    """Campaign case 93 (N = 7, 2.1 m from its target, σ_min(J) ≥ 0.035 throughout) ran
    away under the plain damping (4.45 m off, |q̇| up to 3.4e3 rad/s): the task motion fed
    the self-motion faster than k_n = 20 /s took it out. With the dissipative damping its
    self-motion holds at most
    a small share of the kinetic energy (the sampled law's residue, not the continuous
    loop's: there it stays 0) and the arm converges."""
    from pa_osc import simulate
    from pa_osc.tools.campaign import draw_case

    scenario = draw_case(93, duration=2.5, null_space_form="dissipative").scenario
    assert scenario.robot.n == 7
    rollout = simulate(scenario)
    assert rollout.final_error() < 1e-6
    assert float(np.max(rollout.err)) <= float(rollout.err[0])  # never farther than at the start
    assert float(np.max(np.abs(rollout.dq))) < 150.0
    assert float(np.max(np.abs(rollout.p1 - rollout.p1[0]))) < 1e-6
