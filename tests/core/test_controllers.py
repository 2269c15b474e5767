"""pa_osc.core.laws and pa_osc.core.controller: the laws against eqs. 15, 20 and 22
computed here, and the controller."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from pa_osc import ConfigError, Robot, project
from pa_osc.core.controller import OperationalSpaceController
from pa_osc.core.laws import InverseDynamicsLaw, PDLaw, gain_matrix
from pa_osc.core.objectives import JointRangeObjective
from pa_osc.core.qp import QPSettings, TorqueQP
from pa_osc.core.tasks import Reference, SetPoint, Sinusoid

ROOT = Path(__file__).resolve().parents[2]
KP = np.array([[40.0, 5.0], [5.0, 25.0]])  # symmetric, not diagonal: catches transposes
KD = np.diag([12.0, 7.0])


@functools.cache
def robot(n: int) -> Robot:
    if n == 3:
        return Robot.from_config(ROOT / "configs/robots/pa2.yaml")
    if n == 4:
        return Robot.from_config(ROOT / "configs/robots/pa3.yaml")
    return Robot.uniform(n, convention="standard")


def states(n: int, seed: int, count: int = 4):
    """Seeded random (q [rad], q̇ [rad/s], reference) for an N-joint arm."""
    rng = np.random.default_rng([seed, n])
    for _ in range(count):
        q = rng.uniform(-np.pi, np.pi, n)
        dq = rng.uniform(-2.0, 2.0, n)
        ref = Reference(rng.uniform(-1.5, 1.5, 2), rng.normal(0, 0.5, 2), rng.normal(0, 2, 2))
        yield q, dq, ref


def direct_projection(M: np.ndarray, Jx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """P = I − A⁺A with A the first row of M, and J = Jx P, from scratch."""
    A = M[0:1, :]
    P = np.eye(M.shape[0]) - A.T @ A / float((A @ A.T)[0, 0])
    return P, Jx @ P


N_VALUES = [3, 4, 5]


@pytest.mark.parametrize("n", N_VALUES)
def test_pd_law_is_eq_15(n: int) -> None:
    arm = robot(n)
    law = PDLaw(KP, KD, momentum="zero")  # as printed: damps J q̇ = Jx P q̇
    for q, dq, ref in states(n, seed=1):
        terms = arm.terms(q, dq)
        _, J = direct_projection(np.array(terms.M), np.array(terms.Jx))
        e = ref.x - np.array(terms.x)
        expected = J.T @ KP @ e - J.T @ KD @ J @ dq
        np.testing.assert_allclose(law.tau_osc(project(terms), ref), expected, atol=1e-10)


def eq_20(state, ref: Reference, kp: np.ndarray, kd: np.ndarray) -> np.ndarray:
    """τ_osc = Jᵀ F of eq. 20 (τ0 = 0) as printed, with the paper's c̄, explicit inverses."""
    J, Jdot, dq = np.array(state.J), np.array(state.Jdot), np.array(state.terms.dq)
    P, M = np.array(state.P), np.array(state.terms.M)
    A_pinv, Adot = np.array(state.A_pinv), np.array(state.Adot)
    cbar = P @ state.terms.h + P @ M @ state.Pdot @ dq + A_pinv @ (Adot @ dq)  # p1 = 0 form
    Mbar_inv = np.linalg.inv(np.array(state.Mbar))
    Lambda = np.linalg.inv(J @ Mbar_inv @ J.T)
    e = ref.x - np.array(state.x)
    de = ref.dx - J @ dq
    F = Lambda @ (ref.ddx + kd @ de + kp @ e) + Lambda @ (J @ Mbar_inv @ cbar - Jdot @ dq)
    return J.T @ F


@pytest.mark.parametrize("n", N_VALUES)
def test_inverse_dynamics_law_is_eq_20(n: int) -> None:
    arm = robot(n)
    law = InverseDynamicsLaw(KP, KD, null_space_damping=0.0, momentum="zero")  # the paper's law
    for q, dq, ref in states(n, seed=2):
        state = project(arm.terms(q, dq))
        expected = eq_20(state, ref, KP, KD)
        np.testing.assert_allclose(law.tau_osc(state, ref), expected, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("n", N_VALUES)
def test_inverse_dynamics_law_commands_the_task_acceleration(n: int) -> None:
    """With P τ realized exactly, ẍ = Jx q̈ + J̇x q̇ = ẍ_d + Kd ė + Kp e, any p1 = A q̇."""
    arm = robot(n)
    law = InverseDynamicsLaw(KP, KD)
    for q, dq, ref in states(n, seed=3):
        state = project(arm.terms(q, dq))
        tau = law.tau_osc(state, ref)
        ddq = np.linalg.solve(state.Mbar, state.P @ tau - state.cbar)
        ddx = state.terms.Jx @ ddq + state.terms.dJx @ dq
        e = ref.x - state.x
        de = ref.dx - state.terms.Jx @ dq
        np.testing.assert_allclose(ddx, ref.ddx + KD @ de + KP @ e, rtol=1e-8, atol=1e-8)


def objective(n: int) -> JointRangeObjective:
    joints = (0, 2, 3) if n >= 4 else (0, 2)
    return JointRangeObjective(
        joints, tuple(-np.pi + 0.2 * j for j in joints), tuple(np.pi for _ in joints), k0=10.0
    )


@pytest.mark.parametrize("n", [4, 5, 6])
@pytest.mark.parametrize("kv", [0.0, 2.0])
def test_null_space_term_leaves_the_task_acceleration_alone(n: int, kv: float) -> None:
    arm = robot(n)
    plain = InverseDynamicsLaw(KP, KD, null_space_damping=0.0)
    secondary = objective(n)
    law = InverseDynamicsLaw(KP, KD, secondary=secondary, null_space_damping=kv)
    for q, dq, ref in states(n, seed=4):
        state = project(arm.terms(q, dq))
        Mbar = np.array(state.Mbar)
        P, J = np.array(state.P), np.array(state.J)
        difference = law.tau_osc(state, ref) - plain.tau_osc(state, ref)
        # eq. 22 computed here: τ0 = M̄ q̈0 + c̄ through (I − Jᵀ J^T#)
        dq0 = -secondary.k0 * secondary.gradient(q)
        ddq0 = -secondary.k0 * secondary.hessian_diagonal(n) * dq + kv * (dq0 - dq)
        tau0 = Mbar @ ddq0 + state.cbar
        Mbar_inv = np.linalg.inv(Mbar)
        Lambda = np.linalg.inv(J @ Mbar_inv @ J.T)
        null = np.eye(n) - J.T @ Lambda @ J @ Mbar_inv @ P
        np.testing.assert_allclose(difference, null @ tau0, rtol=1e-9, atol=1e-9)
        assert np.linalg.norm(difference) > 1e-3  # the secondary task does act
        # ... but not on the task: J M̄⁻¹ P (τ − τ_plain) = 0
        task_effect = J @ Mbar_inv @ P @ difference
        assert np.linalg.norm(task_effect) <= 1e-10 * max(1.0, np.linalg.norm(difference))


@pytest.mark.parametrize("n", [4, 6])
def test_joint_range_objective_against_finite_differences(n: int) -> None:
    secondary = objective(n)
    rng = np.random.default_rng(5)
    h = 1e-5
    eye = np.eye(n)
    for _ in range(4):
        q = rng.uniform(-3.0, 3.0, n)
        dq = rng.uniform(-2.0, 2.0, n)
        gradient_fd = np.array(
            [(secondary.value(q + h * d) - secondary.value(q - h * d)) / (2 * h) for d in eye]
        )
        np.testing.assert_allclose(secondary.gradient(q), gradient_fd, atol=1e-9)
        hessian_fd = np.array(
            [(secondary.gradient(q + h * d) - secondary.gradient(q - h * d)) / (2 * h) for d in eye]
        )
        np.testing.assert_allclose(np.diag(secondary.hessian_diagonal(n)), hessian_fd, atol=1e-8)
        # q̈0 is the time derivative of q̇0 = −k0 ∇H along q̇
        dq0, ddq0 = secondary.desired_motion(q, dq)
        np.testing.assert_allclose(dq0, -secondary.k0 * secondary.gradient(q))
        ddq0_fd = (
            secondary.desired_motion(q + h * dq, dq)[0]
            - secondary.desired_motion(q - h * dq, dq)[0]
        ) / (2 * h)
        np.testing.assert_allclose(ddq0, ddq0_fd, atol=1e-8)


def test_joint_range_objective_is_zero_at_mid_range_and_refuses_bad_bounds() -> None:
    secondary = JointRangeObjective((0, 2), (-1.0, 0.0), (1.0, 2.0), k0=3.0)
    q_mid = np.array([0.0, 5.0, 1.0, -7.0])  # joints 1 and 3 at mid-range; others free
    assert secondary.value(q_mid) == 0.0
    np.testing.assert_array_equal(secondary.gradient(q_mid), 0.0)
    # at the upper bound of one joint: ((1 − 0)/2)² / (2·2)
    assert secondary.value(np.array([1.0, 0.0, 1.0, 0.0])) == pytest.approx(0.25 / 4)
    with pytest.raises(ConfigError, match="upper bound must exceed"):
        JointRangeObjective((0,), (1.0,), (1.0,))
    with pytest.raises(ConfigError, match="k0 must be > 0"):
        JointRangeObjective((0,), (-1.0,), (1.0,), k0=0.0)
    with pytest.raises(ConfigError, match="one lower and upper bound per joint"):
        JointRangeObjective((0, 1), (-1.0,), (1.0,))


def test_gain_matrix_accepts_scalars_pairs_and_matrices_and_refuses_the_rest() -> None:
    np.testing.assert_array_equal(gain_matrix(3.0), 3.0 * np.eye(2))
    np.testing.assert_array_equal(gain_matrix([1.0, 2.0]), np.diag([1.0, 2.0]))
    np.testing.assert_array_equal(gain_matrix(KP), KP)
    assert not gain_matrix(KP).flags.writeable
    for bad in (-1.0, [1.0, -2.0], [[1.0, 0.0], [0.0, np.nan]], [1.0, 2.0, 3.0]):
        with pytest.raises(ConfigError, match="kp"):
            gain_matrix(bad, "kp")


@pytest.mark.parametrize("n", [3, 4])
@pytest.mark.parametrize("law", ["pd", "id"])
def test_controller_torques_have_the_motor_shape_and_respect_the_limits(n: int, law: str) -> None:
    arm = robot(n)
    limit = 0.8  # tight, so that the limits bind
    lower, upper = -np.full(n - 1, limit), np.full(n - 1, limit)
    control_law = PDLaw(KP, KD) if law == "pd" else InverseDynamicsLaw(KP, KD)
    task = Sinusoid(center=[0.5, 1.0], amplitude=[0.2, 0.0], omega=2.0)
    controller = OperationalSpaceController(
        arm, control_law, task, qp=QPSettings(r=5.0), torque_limits=(lower, upper)
    )
    assert controller.last is None
    saturated = 0
    for k, (q, dq, _) in enumerate(states(n, seed=6, count=6)):
        u = controller.torques(0.1 * k, q, dq)
        assert u.shape == (n - 1,)
        assert np.all(u >= lower - 1e-9) and np.all(u <= upper + 1e-9)
        last = controller.last
        assert last is not None
        np.testing.assert_array_equal(last.u, u)
        assert last.t == 0.1 * k
        np.testing.assert_allclose(last.x_des, task.reference(0.1 * k).x)
        np.testing.assert_allclose(last.x, arm.ee_position(q), atol=1e-12)
        assert last.err == pytest.approx(np.linalg.norm(last.x_des - last.x))
        np.testing.assert_allclose(
            last.tau_osc, control_law.tau_osc(last.state, task.reference(0.1 * k))
        )
        np.testing.assert_array_equal(last.qp.saturated, np.isclose(np.abs(u), limit, atol=1e-9))
        saturated += int(np.any(last.qp.saturated))
    assert saturated > 0, "the limits should bind in some of these states"
    controller.reset()
    assert controller.last is None


def test_controller_default_limits_are_the_robots() -> None:
    arm = robot(3)
    controller = OperationalSpaceController(arm, PDLaw(50.0, 50.0), SetPoint([1.0, 1.0]))
    np.testing.assert_array_equal(controller.torque_limits[0], arm.torque_limits[0])
    np.testing.assert_array_equal(controller.torque_limits[1], arm.torque_limits[1])
    q = np.array([0.3, 0.4, 0.5])
    u = controller.torques(0.0, q, np.zeros(3))
    assert np.all(np.abs(u) <= arm.torque_limits[1] + 1e-9)


def _controller(n: int, law: str) -> OperationalSpaceController:
    control_law = PDLaw(KP, KD) if law == "pd" else InverseDynamicsLaw(KP, KD)
    task = Sinusoid(center=[0.5, 1.0], amplitude=[0.2, 0.1], omega=2.0)
    limit = np.full(n - 1, 0.8)  # tight, so that the limits bind in some states
    return OperationalSpaceController(
        robot(n), control_law, task, qp=QPSettings(r=5.0), torque_limits=(-limit, limit)
    )


@pytest.mark.parametrize("n", [3, 5])
@pytest.mark.parametrize("law", ["pd", "id"])
def test_lean_torques_and_full_step_agree_to_the_bit(n: int, law: str) -> None:
    # torques() is the lean path of step(): the same u, τ_osc and diagnostics at every
    # state of a sequence (each controller warm-starts its own QP along the same path)
    lean, full = _controller(n, law), _controller(n, law)
    for k, (q, dq, _) in enumerate(states(n, seed=7, count=8)):
        t = 0.05 * k
        u = lean.torques(t, q, dq)
        step = full.step(t, q, dq)
        np.testing.assert_array_equal(u, step.u)
        diagnostics = lean.diagnostics()
        last = lean.last
        assert last is not None and full.last is step
        for record in (diagnostics, full.diagnostics()):
            np.testing.assert_array_equal(record.u, u)
            np.testing.assert_array_equal(record.tau_osc, step.tau_osc)
            np.testing.assert_array_equal(record.x, step.x)
            np.testing.assert_array_equal(record.x_des, step.x_des)
            assert (record.err, record.sigma_min, record.p1) == (step.err, step.sigma_min, step.p1)
            assert record.qp_iterations == step.qp.iterations
            assert record.qp_status == step.qp.status_code == 0
            np.testing.assert_array_equal(record.saturated, step.qp.saturated)
        np.testing.assert_array_equal(last.tau_osc, step.tau_osc)
        assert last.sigma_min == step.sigma_min
        assert last.p1 == step.p1
        # the state's P and J are arrays built on demand; at N = 3 the step ran on floats
        # (core/pa2_kernel.py), so its σ_min and p1 agree with them to round-off
        exact = n != 3
        assert step.sigma_min == pytest.approx(step.state.sigma_min(), rel=0 if exact else 1e-12)
        assert step.p1 == pytest.approx(step.state.p1, rel=0 if exact else 1e-12, abs=1e-15)
        np.testing.assert_array_equal(last.state.P, step.state.P)
        np.testing.assert_array_equal(step.qp.realized, step.qp.realized)
        assert not step.x.flags.writeable and not step.state.J.flags.writeable


def test_the_diagnostics_of_a_controller_that_has_not_stepped_are_refused() -> None:
    controller = _controller(3, "pd")
    with pytest.raises(RuntimeError, match="call torques"):
        controller.diagnostics()
    controller.torques(0.0, np.array([0.3, 0.4, 0.5]), np.zeros(3))
    controller.reset()
    assert controller.last is None
    with pytest.raises(RuntimeError, match="no control step yet"):
        controller.diagnostics()


def test_a_step_keeps_its_values_after_later_steps() -> None:
    # the step's arrays are its own: the controller's next pass (its own pin.Data, the
    # QP's work arrays) must not change a ControlStep already handed out
    import copy

    controller = _controller(4, "id")
    sequence = list(states(4, seed=8, count=3))
    first = controller.step(0.0, sequence[0][0], sequence[0][1])
    saved = copy.deepcopy(first)
    for k, (q, dq, _) in enumerate(sequence[1:], start=1):
        controller.torques(0.1 * k, q, dq)
    for name in ("u", "tau_osc", "x", "x_des"):
        np.testing.assert_array_equal(getattr(first, name), getattr(saved, name))
    np.testing.assert_array_equal(first.qp.problem.H, saved.qp.problem.H)
    np.testing.assert_array_equal(first.state.Mbar, saved.state.Mbar)
    np.testing.assert_array_equal(first.terms.q, sequence[0][0])


def test_controller_refuses_a_state_of_the_wrong_shape() -> None:
    from pa_osc.errors import ModelError

    controller = _controller(3, "pd")
    with pytest.raises(ModelError, match=r"shape \(3,\)"):
        controller.torques(0.0, np.zeros(4), np.zeros(4))


@pytest.mark.parametrize("n", [3, 4, 5])
def test_the_null_space_term_has_no_effect_at_n_3(n: int) -> None:
    """P (I − Jᵀ J^T#) = 0 at N = 3 (rank P = 2 = rank J), not above: at N = 3 the
    damping cannot change the realized torque P τ_osc."""
    from tests.support.reference_laws import inverse_dynamics_reference

    arm = robot(n)
    for q, dq, ref in states(n, seed=30):
        state = project(arm.terms(q, dq))
        P, J = np.array(state.P), np.array(state.J)
        Mbar_inv = np.linalg.inv(np.array(state.Mbar))
        Lambda = np.linalg.inv(J @ Mbar_inv @ J.T)
        null = P @ (np.eye(n) - J.T @ Lambda @ J @ Mbar_inv @ P)
        damped = inverse_dynamics_reference(state, ref, KP, KD, None, 3.0)
        plain = inverse_dynamics_reference(state, ref, KP, KD, None, 0.0)
        if n == 3:
            assert np.max(np.abs(null)) <= 1e-12
            np.testing.assert_allclose(P @ damped, P @ plain, atol=1e-11)
        else:
            assert np.max(np.abs(null)) > 1e-3
            assert np.max(np.abs(P @ (damped - plain))) > 1e-3


def test_null_space_damping_defaults_and_errors() -> None:
    from pa_osc.core.laws import DEFAULT_NULL_SPACE_DAMPING, DEFAULT_SIGMA0

    assert InverseDynamicsLaw(KP, KD).damping == DEFAULT_NULL_SPACE_DAMPING > 0
    assert InverseDynamicsLaw(KP, KD).sigma0 == DEFAULT_SIGMA0 > 0
    assert InverseDynamicsLaw(KP, KD, null_space_damping=0.0).damping == 0.0
    assert InverseDynamicsLaw(KP, KD, null_space_damping=3.5).damping == 3.5
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ConfigError, match="null_space_damping must be"):
            InverseDynamicsLaw(KP, KD, null_space_damping=bad)
        with pytest.raises(ConfigError, match="sigma0 must be"):
            InverseDynamicsLaw(KP, KD, sigma0=bad)


@pytest.mark.parametrize("n", [4, 5])
def test_the_damping_decelerates_the_self_motion(n: int) -> None:
    """With P τ realized, the null-space acceleration is the damping's: for a state at
    the target moving only in the self-motion (A q̇ = 0, Jx q̇ = 0), the law commands
    q̈ with q̇ᵀ M̄ q̈ = −k_n q̇ᵀ M̄ q̇ + (bias terms that vanish as q̇ → 0), so the
    self-motion's kinetic energy falls at rate 2 k_n to first order."""
    arm = robot(n)
    rng = np.random.default_rng(31)
    k_n = 4.0
    for _ in range(3):
        q = rng.uniform(-np.pi, np.pi, n)
        terms = arm.terms(q, np.zeros(n))
        stack = np.vstack([np.array(terms.M)[0:1], np.array(terms.Jx)])
        v = np.linalg.svd(stack)[2][-1]  # a self-motion direction
        dq = 1e-4 * v  # slow: the quadratic bias terms are 1e-4 of the damping
        state = project(arm.terms(q, dq))
        ref = Reference(np.array(state.x), np.zeros(2), np.zeros(2))
        for k, law in ((k_n, InverseDynamicsLaw(KP, KD, null_space_damping=k_n)),
                       (0.0, InverseDynamicsLaw(KP, KD, null_space_damping=0.0))):  # fmt: skip
            tau = law.tau_osc(state, ref)
            ddq = np.linalg.solve(state.Mbar, state.P @ tau - state.cbar)
            power = float(dq @ state.Mbar @ ddq)
            energy = float(dq @ state.Mbar @ dq)
            assert power == pytest.approx(-k * energy, abs=1e-3 * k_n * energy)


@pytest.mark.parametrize("n", [3, 4, 5])
def test_the_formed_laws_equal_the_arm_kernels_at_k1(n: int) -> None:
    """One law family: the formed-matrix branch (any passive set) and the PA^(N-1) kernels
    give the same τ_osc at random arm states, in both null-space damping forms (P τ for
    the ID law at N = 3, where the kernel drops a component along Aᵀ that P removes)."""
    robot = Robot.uniform(n, convention="y_ccw")
    rng = np.random.default_rng(40 + n)
    for _ in range(5):
        state = project(robot.terms(rng.uniform(-np.pi, np.pi, n), rng.uniform(-1, 1, n)))
        ref = Reference(rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2))
        pd = PDLaw(KP, KD)
        np.testing.assert_allclose(
            pd.tau_osc(state, ref),
            state.J.T @ (pd.kp @ (ref.x - state.x) - pd.kd @ state.dx),
            rtol=0,
            atol=1e-10,
        )
        for damping, form in ((0.0, "plain"), (20.0, "plain"), (20.0, "dissipative")):
            law = InverseDynamicsLaw(
                KP, KD, null_space_damping=damping, sigma0=0.0, null_space_form=form
            )
            kernel, formed = law.tau_osc(state, ref), law._formed(state, ref)
            if n == 3:
                kernel, formed = state.P @ kernel, state.P @ formed
            scale = max(1.0, float(np.abs(formed).max()))
            np.testing.assert_allclose(kernel, formed, rtol=0, atol=1e-9 * scale)


def test_the_controller_picks_its_path_from_the_robot_not_its_type() -> None:
    """B = [0; I] with a 2-D task takes the float kernel; a floating base the formed path,
    with the same torque QP on its actuated columns."""
    from pa_osc.core.model import RobotModel
    from tests.support.cyclic_cases import planar_space_robot

    arm = Robot.uniform(3)
    general = RobotModel(arm.urdf, passive_joints=["joint1"], task_dim=2)  # cyclic checks
    for robot in (arm, general):
        controller = OperationalSpaceController(robot, PDLaw(KP, KD), SetPoint(np.zeros(2)))
        assert type(controller._qp) is TorqueQP and controller._pa2 is not None
    space = planar_space_robot()
    controller = OperationalSpaceController(
        space, PDLaw(KP, KD), SetPoint(np.array([0.7, 1.3])), QPSettings(mode="exact")
    )
    assert controller._qp.actuated.tolist() == list(space.actuated) and controller._pa2 is None
    q, v = space.neutral([0.3, 1.2, 0.9]), np.zeros(space.nv)
    u = controller.torques(0.0, q, v)
    d = controller.diagnostics()
    assert u.shape == (3,) and d.x.shape == (2,) and d.p1 == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(RuntimeError, match="diagnostics"):
        controller.step(0.0, q, v)
