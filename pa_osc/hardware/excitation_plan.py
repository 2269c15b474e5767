"""Design an excitation run on the model, inside the envelope, and say how well it excites.

:func:`plan_excitation` builds windowed Fourier references
(:class:`~pa_osc.hardware.excitation.FourierExcitation`) around the measured start:
amplitudes ∝ 1/k (each harmonic asks for a similar velocity) filling the room the
safety envelope leaves each active joint (less a margin) and capped so that the
reference's velocity stays below a share of the velocity limit; a few random phase
sets (seeded). Each candidate is simulated on the model by the same preflight as
``rig run`` (:func:`~pa_osc.hardware.preflight_model.simulate_run`: envelope, torque box,
loop rate, velocity filter, the model's friction) with the joint-space PD; the passing one
whose regressor is best conditioned is taken. When none passes, the amplitudes shrink and
the search repeats; when nothing passes at all, the plan is refused with the reason.

:func:`regressor_condition` is a deliberately simple measure of excitation: the joint
torque regressor of Pinocchio (``computeJointTorqueRegressor``, 10 inertial parameters per
link) with viscous and Coulomb friction columns per joint, stacked over the run; the
base columns are the ones a greedy pass finds linearly independent at random states (the
structurally identifiable set, one representative per group, not the regrouped base
parameters); the condition number is that of those columns scaled to unit norm.
``pa-osc rig identify`` computes the base parameters and its own condition number
more carefully; the two numbers need not agree.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pa_osc.config.rig import RigConfig
from pa_osc.core.model import RobotModel
from pa_osc.core.tasks import SetPoint
from pa_osc.hardware.errors import RigError
from pa_osc.hardware.excitation import FourierExcitation, JointPD
from pa_osc.hardware.preflight_model import Verdict, simulate_run

__all__ = [
    "ExcitationPlan",
    "base_columns",
    "joint_gains",
    "plan_excitation",
    "regressor_condition",
]

MARGIN = 0.25
"""Room [rad] the reference keeps from each active joint's position limit."""
VELOCITY_SHARE = 0.4
"""The reference's peak speed stays below this share of the velocity limit."""
TORQUE_SHARE = 0.95
"""A candidate whose peak |u| on the model exceeds this share of the box is not taken."""
SHRINK = 0.7
"""Factor on the amplitudes after a round in which no candidate passed."""
ROUNDS = 4
"""Amplitude levels tried (1, 0.7, 0.49, 0.34 of the room)."""


def joint_gains(
    robot: RobotModel, q0: np.ndarray, bandwidth: float, damping: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Kp = M_jj ω², Kd = 2 ζ ω M_jj per active joint (ω = 2π ``bandwidth`` [Hz]).

    M_jj is the joint's diagonal inertia at ``q0`` with the other joints held, an upper
    bound of what the joint feels when the passive joint is free, so the loop is at
    least as fast as asked.

    Returns:
        (kp [N·m/rad], kd [N·m·s/rad]), each (N−1,).
    """
    mass = np.diag(pin.crba(robot.model, robot.model.createData(), np.asarray(q0, float)))[1:]
    omega = 2 * math.pi * bandwidth
    return mass * omega**2, 2 * damping * omega * mass


def _regressor_rows(
    robot: RobotModel, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, smoothing: float
) -> np.ndarray:
    """Stacked [Y(q, q̇, q̈) | diag(q̇) | diag(tanh(q̇ / v_s))] over the samples (M N, 12 N)."""
    model = robot.model
    data = model.createData()
    rows = []
    for qi, vi, ai in zip(q, dq, ddq, strict=True):
        inertial = np.array(pin.computeJointTorqueRegressor(model, data, qi, vi, ai))
        rows.append(np.hstack((inertial, np.diag(vi), np.diag(np.tanh(vi / smoothing)))))
    return np.vstack(rows)


def base_columns(robot: RobotModel, smoothing: float = 0.02, seed: int = 0) -> np.ndarray:
    """Indices of regressor columns that are independent at random states (greedy, in order).

    Args:
        robot: the arm.
        smoothing: v_s of the Coulomb column tanh(q̇ / v_s) in [rad/s].
        seed: the random states' seed.
    """
    rng = np.random.default_rng(seed)
    n = robot.n
    samples = 8 * n
    W = _regressor_rows(
        robot,
        rng.uniform(-math.pi, math.pi, (samples, n)),
        rng.normal(0.0, 1.0, (samples, n)),
        rng.normal(0.0, 1.0, (samples, n)),
        smoothing,
    )
    W = W / np.maximum(np.linalg.norm(W, axis=0), 1e-300)
    keep: list[int] = []
    for j in range(W.shape[1]):
        if np.linalg.norm(W[:, j]) < 1e-9:
            continue
        trial = W[:, [*keep, j]]
        if np.linalg.matrix_rank(trial, tol=1e-8) == len(keep) + 1:
            keep.append(j)
    return np.array(keep, dtype=int)


def regressor_condition(
    robot: RobotModel,
    q: np.ndarray,
    dt: float,
    *,
    smoothing: float = 0.02,
    stride: int = 5,
) -> tuple[float, int]:
    """The base regressor's condition number along a sampled joint trajectory.

    Velocities and accelerations are central differences of ``q``; every ``stride``-th
    sample is used (see the module docstring for what the number is and is not).

    Args:
        robot: the model.
        q: joint angles in [rad], (M, N), sampled every ``dt`` [s].
        smoothing: v_s of the Coulomb columns in [rad/s].
        stride: use every ``stride``-th sample.

    Returns:
        (condition number, number of base columns).
    """
    q = np.asarray(q, dtype=float)
    dq = np.gradient(q, dt, axis=0)
    ddq = np.gradient(dq, dt, axis=0)
    cut = slice(2, len(q) - 2, stride)  # the ends' one-sided differences left out
    columns = base_columns(robot, smoothing)
    W = _regressor_rows(robot, q[cut], dq[cut], ddq[cut], smoothing)[:, columns]
    norms = np.linalg.norm(W, axis=0)
    if np.any(norms < 1e-12):
        return math.inf, len(columns)
    s = np.linalg.svd(W / norms, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf, len(columns)


@dataclass(frozen=True)
class ExcitationPlan:
    """The outcome of :func:`plan_excitation`.

    Attributes:
        excitation: the reference to run, or None when refused.
        kp: joint stiffness per active joint in [N·m/rad], (N−1,).
        kd: joint damping per active joint in [N·m·s/rad], (N−1,).
        verdict: the model run of the chosen candidate (or of the last one tried; None
            when the start left no room to try one).
        condition: the base regressor's condition number along the model run.
        base_count: how many base columns the condition number is over.
        scale: the share of the room the amplitudes use.
        checked: model runs made.
        elapsed: wall time in [s].
        reason: why it was refused ("" when accepted).
    """

    excitation: FourierExcitation | None
    kp: np.ndarray
    kd: np.ndarray
    verdict: Verdict | None
    condition: float
    base_count: int
    scale: float
    checked: int
    elapsed: float
    reason: str = ""

    @property
    def ok(self) -> bool:
        """True when an excitation passed the model preflight."""
        return self.excitation is not None

    def controller(self, config: RigConfig) -> JointPD:
        """The joint-space PD that runs the excitation on the rig."""
        if self.excitation is None:
            raise RigError(f"excitation refused: {self.reason}")
        return JointPD(config.robot, self.excitation, self.kp, self.kd, config.torque_limits())


def _room(config: RigConfig, q0: np.ndarray) -> tuple[np.ndarray, str]:
    """The amplitude each active joint has room for [rad], and why not ("" when it has)."""
    lower = np.array(config.safety.position_lower[1:])
    upper = np.array(config.safety.position_upper[1:])
    room = np.minimum(upper - q0[1:], q0[1:] - lower) - MARGIN
    names = [j.name for j in config.joints[1:]]
    for name, r, q in zip(names, room, q0[1:], strict=True):
        if r < 0.05:
            return room, (
                f"{name} starts at {q:+.3f} rad, within {MARGIN + max(r, 0):.2f} rad of its "
                "limit (safety.position_limit): no room to excite it; start nearer the "
                "middle of its range (--q0 on the twin, or move the arm)"
            )
    return np.minimum(room, 1.0), ""


def plan_excitation(
    config: RigConfig,
    q0: Sequence[float],
    duration: float,
    *,
    period: float = 3.0,
    harmonics: int = 3,
    bandwidth: float = 4.0,
    candidates: int = 4,
    seed: int = 0,
) -> ExcitationPlan:
    """Design and preflight an excitation from the measured start ``q0`` [rad].

    Args:
        config: the rig.
        q0: the start [rad], (N,); the run starts and ends there at rest.
        duration: run length in [s] (at least two periods plus the ramps is sensible).
        period: period of the fundamental in [s].
        harmonics: harmonics per active joint (joint j gets k = j, j + N−1, ...).
        bandwidth: the joint PD's bandwidth in [Hz] (:func:`joint_gains`).
        candidates: random phase sets per amplitude level.
        seed: the phases' seed.

    Returns:
        The plan; a refusal (an active joint starting too close to its limit, or no
        candidate passing) is a plan with ``ok`` False and the ``reason``.
    """
    start = time.perf_counter()
    q_start = np.asarray(q0, dtype=float)
    active = config.n - 1
    room, why = _room(config, q_start)
    kp, kd = joint_gains(config.robot, q_start, bandwidth)
    if why:
        return ExcitationPlan(None, kp, kd, None, math.nan, 0, 0.0, 0, 0.0, why)
    total = harmonics * active
    k = np.arange(1, total + 1)
    owner = (k - 1) % active  # harmonic k drives joint owner[k]
    shape = np.zeros((active, total))
    shape[owner, k - 1] = 1.0 / k
    shape /= shape.sum(axis=1, keepdims=True)
    omega = 2 * math.pi / period
    speed = (shape * k * omega).sum(axis=1)  # peak |q̇_d| per rad of amplitude (bound)
    vmax = np.array(config.safety.velocity_limit[1:])
    amplitude = np.minimum(room, VELOCITY_SHARE * vmax / speed)
    ramp = min(period / 2, duration / 4)
    rng = np.random.default_rng(seed)
    x_end = config.robot.ee_position(q_start)
    best: tuple[float, int, FourierExcitation, Verdict] | None = None
    last: Verdict | None = None
    checked, scale = 0, 1.0
    for _ in range(ROUNDS):
        for _ in range(candidates):
            phases = np.where(shape > 0, rng.uniform(0, 2 * math.pi, shape.shape), 0.0)
            excitation = FourierExcitation(
                start=tuple(q_start[1:].tolist()),
                period=period,
                amplitudes=tuple(map(tuple, (shape * (scale * amplitude)[:, None]).tolist())),
                phases=tuple(map(tuple, phases.tolist())),
                duration=duration,
                ramp=ramp,
            )
            pd = JointPD(config.robot, excitation, kp, kd, config.torque_limits())
            verdict = simulate_run(
                config, q0, SetPoint(x_end), duration, law="joint_pd", record=True,
                controller=pd,
            )  # fmt: skip
            checked += 1
            last = verdict
            if not verdict.ok or verdict.peak_torque > TORQUE_SHARE:
                continue
            assert verdict.rollout is not None  # record=True
            cond, count = regressor_condition(
                config.robot,
                verdict.rollout.q,
                config.period,
                smoothing=config.emulator.friction_smoothing,
            )
            if best is None or cond < best[0]:
                best = (cond, count, excitation, verdict)
        if best is not None:
            break
        scale *= SHRINK
    elapsed = time.perf_counter() - start
    if best is None:
        assert last is not None
        why = last.reason or (
            f"the joint PD's torques reach {last.peak_torque * 100:.0f} % of the box "
            f"(more than {TORQUE_SHARE * 100:.0f} %)"
        )
        reason = (
            f"no excitation passed preflight down to {scale / SHRINK * 100:.0f} % of the "
            f"room ({checked} model runs); the last: {why}. Try a longer --period or a "
            "start nearer the middle of the envelope"
        )
        return ExcitationPlan(
            None, kp, kd, last, math.nan, 0, scale / SHRINK, checked, elapsed, reason
        )
    cond, count, excitation, verdict = best
    return ExcitationPlan(excitation, kp, kd, verdict, cond, count, scale, checked, elapsed)
