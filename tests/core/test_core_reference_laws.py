"""The fast law kernels against eqs. 15, 20 and 22 as printed (tests/reference_laws.py).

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
from pa_osc.config.robot_params import CONVENTIONS
from pa_osc.core.controller import OperationalSpaceController
from pa_osc.core.laws import NULL_SPACE_FORMS, InverseDynamicsLaw, PDLaw, inverse_dynamics_bound
from pa_osc.core.objectives import JointRangeObjective
from pa_osc.core.tasks import Reference, SetPoint
from tests.support.closed_form import ChainParams
from tests.support.reference_laws import inverse_dynamics_reference, pd_reference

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
    law = InverseDynamicsLaw(KP, KD, secondary=h, null_space_damping=kv, momentum=momentum)
    worst = 0.0
    for q, dq, ref in states(n, seed=2):
        state = project(robot.terms(q, dq))
        expected = inverse_dynamics_reference(state, ref, KP, KD, h, kv, momentum=momentum)
        scale_ = scale(expected)
        kernels = (law.tau_osc(state, ref), law.tau_osc_arrays(step_arrays(robot, law, q, dq), ref))
        for tau in kernels:
            worst = max(worst, float(np.max(np.abs(tau - expected))) / scale_)
    assert worst <= TOL, f"N = {n}: {worst:.2e}"
    # a reference that differs from the kernel must fail: the test can catch a wrong formula
    wrong = inverse_dynamics_reference(state, ref, KP, KD.T * 1.01, h, kv, momentum=momentum)
    assert np.max(np.abs(wrong - kernels[0])) > 1e3 * TOL * scale_
    # ... and so must the reference of another momentum mode
    other = "zero" if momentum != "zero" else "measured"
    wrong = inverse_dynamics_reference(state, ref, KP, KD, h, kv, momentum=other)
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


@pytest.mark.parametrize("n", [4, 6])
def test_the_default_null_space_form_is_the_plain_damping(n: int) -> None:
    """Without a secondary objective the default law damps with q̈0 = −k_n q̇: bit for bit
    the law whose objective asks for q̇0 = 0 (eq. 22: q̈0 = 0 + k_n (0 − q̇)), the plain
    reference to 1e-12, and not the dissipative one (N ≥ 4, Λ exact: where they differ)."""
    robot = arm(n)
    k_n = 20.0
    default = InverseDynamicsLaw(KP, KD, null_space_damping=k_n, sigma0=0.0)
    assert default.null_space_form == "plain"
    still = InverseDynamicsLaw(KP, KD, secondary=_Still(), null_space_damping=k_n, sigma0=0.0)
    dissipative = InverseDynamicsLaw(
        KP, KD, null_space_damping=k_n, sigma0=0.0, null_space_form="dissipative"
    )
    for q, dq, ref in states(n, seed=21):
        state = project(robot.terms(q, dq))
        tau = default.tau_osc(state, ref)
        np.testing.assert_array_equal(tau, still.tau_osc(state, ref))
        arrays = step_arrays(robot, default, q, dq)
        np.testing.assert_array_equal(
            default.tau_osc_arrays(arrays, ref), still.tau_osc_arrays(arrays, ref)
        )
        np.testing.assert_array_equal(default._formed(state, ref), _formed_plain(state, ref, k_n))
        plain = inverse_dynamics_reference(state, ref, KP, KD, None, k_n)
        assert np.max(np.abs(tau - plain)) <= TOL * scale(plain)
        other = inverse_dynamics_reference(
            state, ref, KP, KD, None, k_n, null_space_form="dissipative"
        )
        assert np.max(np.abs(tau - other)) > 1e3 * TOL * scale(other)
        assert np.max(np.abs(dissipative.tau_osc(state, ref) - other)) <= TOL * scale(other)
        bound = default.tau_bound(state, ref)
        assert bound == inverse_dynamics_bound(state, ref, KP, KD, None, k_n, 0.0)


class _Still:
    """The objective that asks for no motion: q̇0 = 0, d/dt q̇0 = 0."""

    def desired_motion(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros_like(dq), np.zeros_like(dq)


def _formed_plain(state, ref: Reference, k_n: float) -> np.ndarray:
    """The formed law with q̈0 = −k_n q̇, written out (the branch before the damping form)."""
    law = InverseDynamicsLaw(KP, KD, null_space_damping=0.0, sigma0=0.0)
    tau = law._formed(state, ref)  # Jᵀ F alone
    Lambda, _ = law.mobility(state)
    tau0 = state.Mbar.dot(-k_n * state.terms.dq) + state.cbar
    return tau + tau0 - state.J.T.dot(Lambda.dot(state.terms.Jx.dot(state.Nc)).dot(tau0))


@pytest.mark.parametrize("bad", ["Plain", "dissipation", "", None, 1, ["plain"]])
def test_a_bad_null_space_form_is_a_config_error(bad: object) -> None:
    from pa_osc.errors import ConfigError

    with pytest.raises(ConfigError, match=r"null_space_form must be 'plain' or 'dissipative'"):
        InverseDynamicsLaw(KP, KD, null_space_form=bad)  # type: ignore[arg-type]


def near_singular_states(n: int, seed: int, count: int = 4):
    """Seeded states close to the stretched arm (q2..qN ≈ 0: σ_min(J) ≈ 1e-5 m/rad)."""
    rng = np.random.default_rng([seed, n, 5])
    for _ in range(count):
        q = np.concatenate(([rng.uniform(-np.pi, np.pi)], rng.normal(0.0, 1e-5, n - 1)))
        dq = rng.uniform(-2.0, 2.0, n)
        yield (
            q,
            dq,
            Reference(rng.uniform(-1.5, 1.5, 2), rng.normal(0, 0.5, 2), rng.normal(0, 2, 2)),
        )


def half_way_sigma0(n: int, seed: int) -> float:
    """The σ₀ [m/rad] below which about half of ``states(n, seed)`` are truncated.

    A state is truncated when μ₂(J M̄⁻¹ Jᵀ) < σ₀²/tr(PMP): its own threshold is
    √(μ₂ tr(PMP)); the median of those splits the states.
    """
    thresholds = []
    for q, dq, _ in states(n, seed):
        state = project(arm(n).terms(q, dq))
        G = state.J @ np.linalg.inv(state.Mbar) @ state.J.T
        trace = float(np.trace(state.P @ state.terms.M @ state.P))
        thresholds.append(np.sqrt(np.linalg.eigvalsh(G)[0] * trace))
    return float(np.median(thresholds))


def truncated(state, law: InverseDynamicsLaw) -> bool:
    """μ₂(J M̄⁻¹ Jᵀ) < μ₀: the state where the law's Λ is the truncated inverse."""
    G = state.J @ np.linalg.inv(state.Mbar) @ state.J.T
    return bool(np.linalg.eigvalsh(G)[0] < law.mu0(np.array(state.terms.M)))


def worst_difference(robot: Robot, law: InverseDynamicsLaw, cases, reference) -> float:
    """max over cases of max |τ_kernel − τ_reference| / scale, for both kernel paths."""
    worst = 0.0
    for q, dq, ref in cases:
        state = project(robot.terms(q, dq))
        expected = reference(state, ref)
        kernels = (law.tau_osc(state, ref), law.tau_osc_arrays(step_arrays(robot, law, q, dq), ref))
        for tau in kernels:
            worst = max(worst, float(np.max(np.abs(tau - expected))) / scale(expected))
    return worst


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("secondary", [False, True])
@pytest.mark.parametrize("sigma0", [0.0, 1e-3, "half"])
@pytest.mark.parametrize("form", NULL_SPACE_FORMS)
def test_damped_robust_kernel_is_the_reference(n: int, secondary: bool, sigma0, form) -> None:
    """Null-space damping (with and without a secondary objective, in both forms) and the
    truncated Λ: σ₀ = "half" truncates Λ at about half of these states, 1e-3 at none."""
    robot = arm(n)
    if sigma0 == "half":
        sigma0 = half_way_sigma0(n, seed=12)
    h = objective(n) if secondary else None
    k_n = 2.5
    law = InverseDynamicsLaw(
        KP, KD, secondary=h, null_space_damping=k_n, sigma0=sigma0, null_space_form=form
    )

    def reference(state, ref):
        tau = inverse_dynamics_reference(state, ref, KP, KD, h, k_n, sigma0, null_space_form=form)
        if n == 3 and h is None and not truncated(state, law):
            # the kernel skips the damping alone at N = 3 where Λ is exact: it only adds
            # a vector along Aᵀ there; P τ is the same
            undamped = inverse_dynamics_reference(state, ref, KP, KD, None, 0.0, sigma0)
            np.testing.assert_allclose(state.P @ undamped, state.P @ tau, atol=1e-9 * scale(tau))
            return undamped
        return tau

    worst = worst_difference(robot, law, states(n, seed=12), reference)
    assert worst <= TOL, f"N = {n}: {worst:.2e}"


@pytest.mark.parametrize("n", SIZES)
def test_the_truncation_acts_where_it_should(n: int) -> None:
    """The truncation changes τ_osc at states below μ₀ and leaves it bit-for-bit above."""
    robot = arm(n)
    exact = InverseDynamicsLaw(KP, KD, null_space_damping=0.0, sigma0=0.0)
    robust = InverseDynamicsLaw(KP, KD, null_space_damping=0.0, sigma0=half_way_sigma0(n, seed=13))
    below = above = 0
    for q, dq, ref in states(n, seed=13):
        state = project(robot.terms(q, dq))
        lam = np.linalg.eigvalsh(state.J @ np.linalg.inv(state.Mbar) @ state.J.T)
        mu0 = robust.mu0(np.array(state.terms.M))
        difference = np.max(np.abs(robust.tau_osc(state, ref) - exact.tau_osc(state, ref)))
        if lam[0] >= mu0:
            above += 1
            assert difference == 0.0
        else:
            below += 1
            assert difference > 1e-6
    assert below >= 1, "no state below σ₀: the test would not see the truncation"
    assert above >= 1, "no state above σ₀: the test would not see the exact branch"
    assert below + above == STATES


@pytest.mark.parametrize("n", SIZES)
def test_robust_kernel_is_the_reference_near_a_singularity(n: int) -> None:
    """States with σ_min(J) ≈ 1e-5 < σ₀ = 1e-3: the truncated Λ, with damping.

    The kernel forms G = Jx N_c Jxᵀ, the reference J M̄⁻¹ Jᵀ; their round-off δG ≈
    1e-16 ‖G‖ reaches Λ through f′ = 1/μ₀², so the agreement is 1e-12 relative to
    ‖G‖/μ₀ (the conditioning of the truncated inverse), not to 1.
    """
    robot = arm(n)
    sigma0, k_n = 1e-3, 2.0
    law = InverseDynamicsLaw(KP, KD, null_space_damping=k_n, sigma0=sigma0)
    for q, dq, ref in near_singular_states(n, seed=14):
        state = project(robot.terms(q, dq))
        assert state.sigma_min() < sigma0
        G = state.J @ np.linalg.inv(state.Mbar) @ state.J.T
        conditioning = float(np.linalg.norm(G, 2)) / law.mu0(np.array(state.terms.M))
        expected = inverse_dynamics_reference(state, ref, KP, KD, None, k_n, sigma0)
        for tau in (
            law.tau_osc(state, ref),
            law.tau_osc_arrays(step_arrays(robot, law, q, dq), ref),
        ):
            difference = float(np.max(np.abs(tau - expected))) / scale(expected)
            assert difference <= TOL * conditioning, f"N = {n}: {difference:.2e}"
        # and the bound holds there
        assert np.linalg.norm(law.tau_osc(state, ref)) <= law.tau_bound(state, ref)


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("secondary", [False, True])
@pytest.mark.parametrize("form", NULL_SPACE_FORMS)
def test_the_stated_bound_holds_and_stays_finite_at_a_singularity(
    n: int, secondary: bool, form
) -> None:
    """‖τ_osc‖ ≤ tau_bound (with the law's own damping form) at random and near-singular
    states, where the plain law's ‖τ_osc‖ is larger (its factor 1/μ₂ has no bound)."""
    robot = arm(n)
    h = objective(n) if secondary else None
    law = InverseDynamicsLaw(
        KP, KD, secondary=h, null_space_damping=3.0, sigma0=1e-2, null_space_form=form
    )
    plain = InverseDynamicsLaw(KP, KD, secondary=h, null_space_damping=3.0, sigma0=0.0)
    for q, dq, ref in [*states(n, seed=15), *near_singular_states(n, seed=16)]:
        state = project(robot.terms(q, dq))
        bound = law.tau_bound(state, ref)
        assert np.isfinite(bound)
        assert np.linalg.norm(law.tau_osc(state, ref)) <= bound
        if state.sigma_min() < 1e-4:
            robust_norm = np.linalg.norm(law.tau_osc(state, ref))
            assert np.linalg.norm(plain.tau_osc(state, ref)) > 10.0 * robust_norm
    assert plain.tau_bound(state, ref) == np.inf
