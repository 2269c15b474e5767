"""pa_osc.core.pa2_kernel: the PA² step on floats held to the numpy path at random states."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from pa_osc import Robot
from pa_osc.core.controller import OperationalSpaceController
from pa_osc.core.laws import InverseDynamicsLaw, PDLaw
from pa_osc.core.objectives import JointRangeObjective
from pa_osc.core.pa2_kernel import PA2Kernel, pa2_kernel
from pa_osc.core.projection import projector
from pa_osc.core.qp import QPSettings, TorqueQP
from pa_osc.core.step_work import PA2StepArrays, StepArrays
from pa_osc.core.tasks import SetPoint, Sinusoid
from pa_osc.tools.campaign import RANGES, make_robot

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _arm(rng: np.random.Generator) -> Robot:
    links = [tuple(rng.uniform(*RANGES[name]) for name in RANGES) for _ in range(3)]
    return make_robot(links, 10.0)


def _pass(robot: Robot, q: np.ndarray, dq: np.ndarray) -> tuple[Any, ...]:
    model, data, ee = robot.model, robot.model.createData(), robot.ee_frame_id
    M = pin.crba(model, data, q)
    C = pin.computeCoriolisMatrix(model, data, q, dq)
    xx, xy, _ = pin.updateFramePlacement(model, data, ee).translation.tolist()
    Jx = pin.getFrameJacobian(model, data, ee, LWA)[:2]
    dJx = pin.getFrameJacobianTimeVariation(model, data, ee, LWA)[:2]
    Minv = pin.computeMinverse(model, data, q)
    return M, C, xx, xy, Jx, dJx, Minv


def _gains(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    root = rng.normal(size=(2, 2))
    return root @ root.T + np.eye(2), np.diag(rng.uniform(1.0, 30.0, 2))


@pytest.mark.parametrize("law_name", ["pd", "id"])
@pytest.mark.parametrize("mode", ["paper", "exact"])
@pytest.mark.parametrize("sigma0", [0.0, 1e-2])
def test_the_float_step_is_the_numpy_paths_to_round_off(
    law_name: str, mode: str, sigma0: float
) -> None:
    """τ_osc, H, g and p1 at random arms, states, gains and references, against the
    law's numpy kernel and the QP's build, to 1e-12 relative."""
    rng = np.random.default_rng([3, len(law_name), len(mode), int(sigma0 * 100)])
    compared = 0
    for _ in range(60):
        robot = _arm(rng)
        q, dq = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3.0, 3.0, 3)
        kp, kd = _gains(rng)
        law = PDLaw(kp, kd) if law_name == "pd" else InverseDynamicsLaw(kp, kd, sigma0=sigma0)
        qp = TorqueQP(range(1, 3), -np.full(2, 1e3), np.full(2, 1e3), QPSettings(mode=mode, r=3.0))
        kernel = pa2_kernel(law, qp, 3)
        assert isinstance(kernel, PA2Kernel)
        task = Sinusoid(rng.uniform(-1, 1, 2), rng.uniform(0, 0.3, 2), omega=rng.uniform(0.5, 5))
        t = float(rng.uniform(0, 3))
        M, C, xx, xy, Jx, dJx, Minv = _pass(robot, q, dq)
        done = kernel(M, C, Jx, dJx, Minv, dq, xx, xy, task.reference_values(t))
        P = projector(M)[0]
        arrays = StepArrays(q, dq, M, C, xx, xy, Jx, dJx, Minv, P, Jx.dot(P))
        tau = law.tau_osc_arrays(arrays, task.reference(t))
        if done is None:  # Λ truncated: the numpy path answers; only with σ₀ > 0
            assert law_name == "id" and sigma0 > 0
            continue
        if arrays.sigma_min() < 0.05:
            continue  # Λ is ill-conditioned there: round-off, not the formula, would differ
        problem = qp.build(P, tau)
        floats_problem, p1 = done
        tau_floats, H, g = floats_problem.tau_osc, floats_problem.H, floats_problem.g
        assert floats_problem.P is None and floats_problem.lower is qp.lower
        scale = 1e-12 * (1.0 + float(np.abs(tau).max()))
        np.testing.assert_allclose(tau_floats, tau, rtol=0, atol=scale)
        np.testing.assert_allclose(H, problem.H, rtol=0, atol=1e-12 * np.abs(problem.H).max())
        np.testing.assert_allclose(g, problem.g, rtol=0, atol=scale * (1 + 2 * 3.0))
        assert p1 == pytest.approx(float(M[0].dot(dq)), rel=1e-12, abs=1e-14)
        floats = PA2StepArrays(q, dq, M, C, xx, xy, Jx, dJx, Minv, p1, (0.0,) * 6)
        full = floats.full()
        assert floats.sigma_min() == pytest.approx(full.sigma_min(), rel=1e-9, abs=1e-12)
        np.testing.assert_array_equal(full.P, P)
        compared += 1
    assert compared > 25


def test_a_truncated_inverse_hands_the_step_to_the_numpy_path() -> None:
    """Near a constrained singularity with σ₀ > 0 the kernel declines; the controller's
    u is then the numpy path's (a controller without the kernel gives the same u)."""
    robot = make_robot([(1.0, 1.0, 0.5, 1 / 12)] * 3, 10.0)
    law = InverseDynamicsLaw(np.eye(2) * 100, np.eye(2) * 20, sigma0=0.05)
    task = SetPoint(np.array([0.5, 1.5]))
    fast = OperationalSpaceController(robot, law, task)
    plain = OperationalSpaceController(robot, law, task)
    plain._pa2 = None  # the numpy path at every state
    assert fast._pa2 is not None
    stretched, dq = np.array([0.3, 1e-4, -1e-4]), np.array([0.2, -0.1, 0.3])
    M, C, xx, xy, Jx, dJx, Minv = _pass(robot, stretched, dq)
    assert fast._pa2(M, C, Jx, dJx, Minv, dq, xx, xy, task.reference_values(0.0)) is None
    np.testing.assert_array_equal(
        fast.torques(0.0, stretched, dq), plain.torques(0.0, stretched, dq)
    )
    assert isinstance(fast.last.arrays, StepArrays)  # type: ignore[union-attr]


def test_the_controllers_float_and_numpy_paths_agree_along_a_run() -> None:
    """u, τ_osc and the diagnostics of the two paths along a tracking run, to round-off."""
    robot = make_robot([(1.2, 0.9, 0.4, 0.1), (0.8, 1.1, 0.6, 0.08), (0.5, 0.7, 0.5, 0.1)], 5.0)
    law = InverseDynamicsLaw(np.eye(2) * 100, np.eye(2) * 20)
    task = Sinusoid(np.array([0.8, 1.2]), np.array([0.1, 0.2]), omega=3.0)
    fast = OperationalSpaceController(robot, law, task)
    plain = OperationalSpaceController(robot, law, task)
    plain._pa2 = None
    rng = np.random.default_rng(5)
    for k in range(40):
        q, dq = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2.0, 2.0, 3)
        t = 0.01 * k
        np.testing.assert_allclose(fast.torques(t, q, dq), plain.torques(t, q, dq), atol=1e-9)
        a, b = fast.diagnostics(), plain.diagnostics()
        np.testing.assert_allclose(a.tau_osc, b.tau_osc, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(a.x_des, b.x_des)
        assert a.sigma_min == pytest.approx(b.sigma_min, rel=1e-9, abs=1e-12)
        assert a.p1 == pytest.approx(b.p1, rel=1e-12, abs=1e-14)
        assert a.qp_status == b.qp_status == 0


def test_only_the_covered_laws_and_arms_get_the_kernel() -> None:
    kp, kd = np.eye(2), np.eye(2)
    qp = TorqueQP(range(1, 3), -np.ones(2), np.ones(2))
    assert pa2_kernel(PDLaw(kp, kd), qp, 3) is not None
    assert pa2_kernel(InverseDynamicsLaw(kp, kd), qp, 3) is not None
    assert pa2_kernel(PDLaw(kp, kd), TorqueQP(range(1, 4), -np.ones(3), np.ones(3)), 4) is None
    # two motors that are not joints 2 and 3 of a PA²: the general path
    assert pa2_kernel(PDLaw(kp, kd), TorqueQP([0, 2], -np.ones(2), np.ones(2)), 3) is None
    assert pa2_kernel(PDLaw(kp, kd, momentum="zero"), qp, 3) is None
    assert pa2_kernel(InverseDynamicsLaw(kp, kd, momentum=0.1), qp, 3) is None
    secondary = JointRangeObjective((1, 2), (-2.0, -2.0), (2.0, 2.0), k0=1.0)
    assert pa2_kernel(InverseDynamicsLaw(kp, kd, secondary=secondary), qp, 3) is None


def test_a_new_law_or_a_reset_rebuilds_the_kernel() -> None:
    """Assigning controller.law (or resetting after a change of limits) takes effect at
    the next step on the PA² path too: the same u as a controller built with it."""
    rng = np.random.default_rng(21)
    robot = _arm(rng)
    task = SetPoint(np.array([0.4, 1.2]))
    q, dq = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-1.0, 1.0, 3)
    controller = OperationalSpaceController(robot, PDLaw(np.eye(2) * 10, np.eye(2)), task)
    controller.torques(0.0, q, dq)
    stronger = PDLaw(np.eye(2) * 50, np.eye(2) * 5)
    controller.law = stronger
    controller.reset()
    fresh = OperationalSpaceController(robot, stronger, task)
    np.testing.assert_array_equal(controller.torques(0.0, q, dq), fresh.torques(0.0, q, dq))
    controller.law = InverseDynamicsLaw(np.eye(2) * 100, np.eye(2) * 20)
    controller.reset()
    assert controller.torques(0.0, q, dq).shape == (2,)  # M⁻¹ is computed for the ID law
    assert controller._pa2 is not None and controller._pa2.inverse_dynamics


def test_an_arm_whose_task_jacobian_vanishes_is_declined_not_divided_by() -> None:
    """J = Jx P = 0 (Jx's rows along a): G = 0, so det = μ₁ = 0; the kernel declines
    (the matrix path's pseudo-inverse answers) instead of dividing by zero."""
    rng = np.random.default_rng(4)
    root = rng.normal(size=(3, 3))
    M = root @ root.T + 3 * np.eye(3)
    Jx = np.array([M[0], 2.0 * M[0]])
    law = InverseDynamicsLaw(np.eye(2) * 100, np.eye(2) * 20, sigma0=1e-2)
    qp = TorqueQP(range(1, 3), -np.ones(2), np.ones(2))
    kernel = pa2_kernel(law, qp, 3)
    assert kernel is not None
    C, dJx, Minv = rng.normal(size=(3, 3)), rng.normal(size=(2, 3)), np.linalg.inv(M)
    assert kernel(M, C, Jx, dJx, Minv, rng.normal(size=3), 0.5, 0.5, (0.0,) * 6) is None


def test_the_selection_qp_does_not_assume_a_rank_one_hessian() -> None:
    """A general selection B (the cyclic controllers'): BᵀPB is not I − wwᵀ, so the
    polish guesses without the structure and stays exact (against enumeration)."""
    from tests.core.test_qp import solve_box_qp_by_enumeration

    rng = np.random.default_rng(8)
    actuated = [2, 3, 4, 5, 6, 7]
    polished = 0
    for _ in range(20):
        S = rng.normal(size=(2, 8))
        P = np.eye(8) - S.T @ np.linalg.solve(S @ S.T, S)
        tau = rng.normal(0.0, 4.0, 8)
        qp = TorqueQP(actuated, -np.ones(6), np.ones(6), QPSettings(mode="exact"))
        assert qp.selection.rank_one(P, 1.0, 1.0) is None  # two unactuated coordinates
        u = qp.solve(qp.build(P, tau))
        rows = P[actuated]
        expected, active = solve_box_qp_by_enumeration(
            rows[:, actuated], -rows.dot(tau), -np.ones(6), np.ones(6)
        )
        np.testing.assert_allclose(u, expected, atol=1e-9)
        if active.any():
            np.testing.assert_array_equal(u[active], expected[active])
            polished += qp.report.refinement == "polished"
    assert polished > 5


def test_the_kernel_is_chosen_by_capability_not_by_exact_type() -> None:
    """A subclass that keeps the law's formulas gets the float step; one that overrides
    them runs its own (where exact-type dispatch sent both down one path)."""
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Tagged(PDLaw):  # same formulas, another class
        tag: str = "rig"

    @dataclass(frozen=True)
    class Scaled(PDLaw):  # its own eq. 15
        def tau_osc_arrays(self, arrays, ref):  # type: ignore[no-untyped-def]
            return 2.0 * super().tau_osc_arrays(arrays, ref)

    kp, kd = np.eye(2), np.eye(2)
    qp = TorqueQP([1, 2], -np.ones(2), np.ones(2))
    assert Tagged(kp, kd).float_kernel == "pd" and pa2_kernel(Tagged(kp, kd), qp, 3) is not None
    assert Scaled(kp, kd).float_kernel is None and pa2_kernel(Scaled(kp, kd), qp, 3) is None
    robot = Robot.uniform(3)
    controller = OperationalSpaceController(robot, Scaled(kp, kd), SetPoint(np.array([1.0, 1.0])))
    reference = OperationalSpaceController(robot, PDLaw(kp, kd), SetPoint(np.array([1.0, 1.0])))
    q, dq = np.array([0.3, 0.5, -0.4]), np.array([0.1, -0.2, 0.3])
    controller.torques(0.0, q, dq)
    reference.torques(0.0, q, dq)
    np.testing.assert_allclose(
        controller.diagnostics().tau_osc, 2.0 * reference.diagnostics().tau_osc, atol=1e-12
    )
