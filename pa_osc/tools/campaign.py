"""The random campaign: seeded random arms, starts and set-points, in closed loop.

Each case draws an arm (N joints, masses, lengths, centres of mass and inertias in the
ranges of :data:`RANGES`), a well-conditioned start at rest (σ_min(J) ≥
:data:`MIN_SIGMA` × reach) and a reachable set-point near it (the tip of a posture
≤ :data:`MAX_OFFSET` rad away in every joint, itself well-conditioned), and runs the
inverse-dynamics law in exact QP mode with loose torque limits against the true
plant. ``pa-osc campaign`` prints the summary the robustness claims rest on: the share
that converged to :data:`CONVERGED` m, the worst momentum drift, the worst ‖τ_osc‖ and
every exception.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import time
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pa_osc.config.robot import Robot
from pa_osc.config.robot_params import LinkParams, RobotConfig
from pa_osc.config.scenario import Scenario
from pa_osc.core.laws import NullSpaceForm, check_null_space_form
from pa_osc.core.projection import project
from pa_osc.core.qp import QPSettings
from pa_osc.core.tasks import SetPoint
from pa_osc.simulation import simulate, singular_stall

__all__ = [
    "CONVERGED",
    "RANGES",
    "RUNAWAY_MARGIN",
    "RUNAWAY_SPEED",
    "CampaignCase",
    "CaseOutcome",
    "LinkDraw",
    "draw_case",
    "format_summary",
    "make_robot",
    "run_campaign",
    "run_case",
    "sigma_at",
    "summary",
]

RANGES = {
    "mass": (0.2, 5.0),  # [kg]
    "length": (0.3, 1.5),  # [m]
    "com": (0.1, 0.9),  # fraction of the length
    "inertia": (1 / 30, 1 / 6),  # I_zz / (m L²)
}
"""Ranges of the random link parameters (uniform)."""
MIN_SIGMA = 0.05
"""Minimal σ_min(J) of the start and the set-point posture, relative to the reach."""
MAX_OFFSET = 0.4
"""Largest joint offset [rad] of the set-point posture from the start."""
CONVERGED = 1e-6
"""A case converged when its final ‖e‖ is below this [m]."""
LOOSE_LIMIT = 1e4
"""Torque limit [N·m] of every motor: loose, so the law is realized exactly."""
RUNAWAY_MARGIN = 0.05
"""A case ran away when its ‖e‖ ever exceeded its start value by more than this [m] ..."""
RUNAWAY_SPEED = 1e3
"""... or a joint spun faster than this [rad/s] (or the state became non-finite).

The guarantee behind it (docs/mathematics.md, "Null-space damping"): with P τ_osc
realized and Λ exact, the task error follows ë + Kd ė + Kp e = 0 (from rest with
Kd² ≥ 4 Kp, the campaign's Kp = 100, Kd = 20: ‖e(t)‖ ≤ ‖e(0)‖); with
``null_space_form="dissipative"`` the self-motion's kinetic energy also decays at 2 k_n,
so the arm's kinetic energy is the task's."""


@dataclass(frozen=True)
class CampaignCase:
    """One drawn case.

    Attributes:
        seed: the seed it was drawn from.
        scenario: the closed-loop case (ID law, exact QP, loose limits, at rest).
    """

    seed: int
    scenario: Scenario


@dataclass(frozen=True)
class CaseOutcome:
    """What one case did.

    Attributes:
        seed: the case's seed.
        n: joints N.
        final_error: ‖e‖ at the end [m] (nan if it raised).
        converged: final_error < :data:`CONVERGED`.
        max_p1_drift: max |p1(t) − p1(0)| [kg·m²/s].
        max_tau_osc: max ‖τ_osc‖ over the run [N·m].
        max_dq: max |q̇| [rad/s].
        min_sigma: min σ_min(J) over the run.
        error: the failure (type, time, message; from ``meta["error"]``), "" when none.
        wall: wall time [s].
        substeps_max: most RK4 substeps the plant used in one period.
        start_error: ‖e‖ at t = 0 [m].
        max_error: max ‖e‖ over the run [m].
        saturated: share of the steps with a motor at its torque limit.
        stall: the stall warning (:func:`~pa_osc.simulation.simulate.singular_stall`), or "".
    """

    seed: int
    n: int
    final_error: float
    converged: bool
    max_p1_drift: float
    max_tau_osc: float
    max_dq: float
    min_sigma: float
    error: str
    wall: float
    substeps_max: int = 0
    start_error: float = math.nan
    max_error: float = math.nan
    saturated: float = 0.0
    stall: str = ""

    @property
    def runaway(self) -> bool:
        """‖e‖ grew past its start by more than :data:`RUNAWAY_MARGIN`, a joint passed
        :data:`RUNAWAY_SPEED`, or the run failed."""
        if self.error or not (math.isfinite(self.max_error) and math.isfinite(self.max_dq)):
            return True
        return self.max_error > self.start_error + RUNAWAY_MARGIN or self.max_dq > RUNAWAY_SPEED

    def diagnosis(self) -> str:
        """Why the case did not converge, in a few words ('' when it did)."""
        if self.converged:
            return ""
        if self.error:
            return f"failed: {self.error}"
        if self.stall:
            return "stalled at a constrained singularity"
        if self.runaway:
            return "ran away"
        if self.saturated > 0:
            return f"slowed by saturation ({100 * self.saturated:.1f} % of the steps)"
        return "still converging at the end"


LinkDraw = tuple[float, float, float, float]
"""One link as drawn: (mass [kg], length [m], COM fraction, I_zz / (m L²)), in :data:`RANGES`."""


def make_robot(links: Sequence[LinkDraw], torque_limit: float = LOOSE_LIMIT) -> Robot:
    """The arm of drawn links (see :data:`LinkDraw`), ``standard`` convention.

    Args:
        links: one (mass, length, COM fraction, inertia fraction) per link.
        torque_limit: |u| bound of every motor [N·m].
    """
    params = tuple(
        LinkParams(
            mass=mass,
            length=length,
            com=length * com,
            inertia=mass * length**2 * inertia,
        )
        for mass, length, com, inertia in links
    )
    config = RobotConfig(
        name=f"random_{len(params)}",
        convention="standard",
        links=params,
        torque_limits=(torque_limit,) * (len(params) - 1),
    )
    return Robot.from_config(config)


def _random_robot(rng: np.random.Generator, n: int) -> Robot:
    links = []
    for _ in range(n):  # the draw order of the campaign's cases: mass, length, com, inertia
        mass = rng.uniform(*RANGES["mass"])
        length = rng.uniform(*RANGES["length"])
        com = rng.uniform(*RANGES["com"])
        links.append((mass, length, com, rng.uniform(*RANGES["inertia"])))
    return make_robot(links)


def sigma_at(robot: Robot, q: np.ndarray) -> float:
    """σ_min(J) of ``robot`` at joint angles ``q`` [rad] (J the constrained task Jacobian)."""
    return project(robot.terms(q, np.zeros(robot.n))).sigma_min()


def draw_case(
    seed: int,
    *,
    n_range: tuple[int, int] = (3, 7),
    duration: float = 5.0,
    dt: float = 1e-3,
    gains: tuple[float, float] = (100.0, 20.0),
    null_space_form: NullSpaceForm = "plain",
) -> CampaignCase:
    """Draw case ``seed``: an arm, a well-conditioned start and a nearby set-point.

    Args:
        seed: the case's seed (``numpy.random.default_rng(seed)``).
        n_range: smallest and largest N (inclusive).
        duration: run length [s].
        dt: control period [s].
        gains: (Kp [1/s²], Kd [1/s]) of the ID law, isotropic.
        null_space_form: the ID law's null-space damping, ``"plain"`` or
            ``"dissipative"`` (:class:`~pa_osc.core.laws.InverseDynamicsLaw`).
    """
    rng = np.random.default_rng(seed)
    n = int(rng.integers(n_range[0], n_range[1] + 1))
    robot = _random_robot(rng, n)
    reach = robot.reach()[1]
    for _ in range(1000):
        q0 = rng.uniform(-math.pi, math.pi, n)
        q_target = q0 + rng.uniform(-MAX_OFFSET, MAX_OFFSET, n)
        if min(sigma_at(robot, q0), sigma_at(robot, q_target)) >= MIN_SIGMA * reach:
            break
    else:  # pragma: no cover - a thousand ill-conditioned draws in a row
        raise RuntimeError(f"case {seed}: no well-conditioned start found")
    kp, kd = gains
    scenario = Scenario(
        name=f"random_{seed}",
        robot=robot,
        q0=q0,
        law="id",
        kp=kp * np.eye(2),
        kd=kd * np.eye(2),
        task=SetPoint(robot.ee_position(q_target)),
        duration=duration,
        dt=dt,
        qp=QPSettings(mode="exact"),
        null_space_form=null_space_form,
    )
    return CampaignCase(seed, scenario)


def run_case(case: CampaignCase) -> CaseOutcome:
    """Simulate ``case``; a failure (raised, or in ``meta["error"]``) is recorded, not raised.

    The run's warnings (drift, failure, stall) are not repeated: the outcome records them.
    """
    n = case.scenario.robot.n
    start = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rollout = simulate(case.scenario)
    except Exception as exc:  # the campaign records every failure
        return CaseOutcome(
            case.seed, n, math.nan, False, math.nan, math.nan, math.nan, math.nan,
            f"{type(exc).__name__}: {exc}", time.perf_counter() - start,
        )  # fmt: skip
    final = rollout.final_error()
    failure = rollout.meta.get("error")
    error = ""
    if failure:
        error = f"{failure['type']} at t = {failure['t']:g} s: {failure['message']}"
    return CaseOutcome(
        seed=case.seed,
        n=n,
        final_error=final,
        converged=bool(final < CONVERGED),
        max_p1_drift=float(np.max(np.abs(rollout.p1 - rollout.p1[0]))),
        max_tau_osc=float(np.max(np.linalg.norm(rollout.tau_osc, axis=1))),
        max_dq=float(np.max(np.abs(rollout.dq))),
        min_sigma=float(np.min(rollout.sigma_min)),
        error=error,
        wall=time.perf_counter() - start,
        substeps_max=int(rollout.meta.get("substeps_max", 0)),
        start_error=float(rollout.err[0]),
        max_error=float(np.max(rollout.err)),
        saturated=float(np.mean(np.any(rollout.saturated, axis=1))) if len(rollout) else 0.0,
        stall=singular_stall(rollout),
    )


def _run_seed(seed: int, null_space_form: NullSpaceForm = "plain") -> CaseOutcome:
    return run_case(draw_case(seed, null_space_form=null_space_form))


def run_campaign(
    cases: int, *, seed: int = 0, workers: int = 1, null_space_form: NullSpaceForm = "plain"
) -> list[CaseOutcome]:
    """Draw and run cases ``seed`` … ``seed + cases − 1``, in order.

    Args:
        cases: number of cases.
        seed: the first case's seed.
        workers: processes (1: in this process; more: a spawned process pool).
        null_space_form: the ID law's null-space damping, ``"plain"`` (default) or
            ``"dissipative"``.
    """
    return list(iter_campaign(cases, seed=seed, workers=workers, null_space_form=null_space_form))


def iter_campaign(
    cases: int, *, seed: int = 0, workers: int = 1, null_space_form: NullSpaceForm = "plain"
) -> Iterator[CaseOutcome]:
    """The outcomes of :func:`run_campaign` one by one, in order, as they finish (a stop
    signal keeps those already yielded and runs no further case)."""
    check_null_space_form(null_space_form)
    seeds = range(seed, seed + cases)
    run_seed = functools.partial(_run_seed, null_space_form=null_space_form)
    if workers <= 1:
        for s in seeds:
            yield run_seed(s)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from pa_osc.sweep.lifeline import die_with_parent

    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(
        max_workers=workers,
        mp_context=context,
        initializer=die_with_parent,  # a killed `pa-osc campaign` leaves no worker behind
        initargs=(os.getpid(),),
    ) as pool:
        try:
            yield from pool.map(run_seed, seeds)
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def summary(outcomes: Sequence[CaseOutcome]) -> dict[str, Any]:
    """The campaign's numbers as plain data (what ``pa-osc campaign --json`` writes)."""
    finite = [o for o in outcomes if not o.error]
    return {
        "cases": len(outcomes),
        "converged": sum(o.converged for o in outcomes),
        "converged_share": sum(o.converged for o in outcomes) / max(len(outcomes), 1),
        "tolerance": CONVERGED,
        "exceptions": len(outcomes) - len(finite),
        "runaways": sum(o.runaway for o in outcomes),
        "worst_p1_drift": max((o.max_p1_drift for o in finite), default=math.nan),
        "worst_tau_osc": max((o.max_tau_osc for o in finite), default=math.nan),
        "outcomes": [
            {**dataclasses.asdict(o), "runaway": o.runaway, "diagnosis": o.diagnosis()}
            for o in outcomes
        ],
    }


def format_summary(outcomes: Sequence[CaseOutcome]) -> str:
    """A few lines: cases, share converged, worst drift and ‖τ_osc‖, exceptions."""
    count = len(outcomes)
    converged = sum(o.converged for o in outcomes)
    failed = [o for o in outcomes if o.error]
    finite = [o for o in outcomes if not o.error]
    runaways = sum(o.runaway for o in outcomes)
    lines = [
        f"cases: {count}, converged to {CONVERGED:g} m: {converged} "
        f"({100.0 * converged / max(count, 1):.1f} %), exceptions: {len(failed)}, "
        f"runaways: {runaways} (‖e‖ > start + {RUNAWAY_MARGIN:g} m or |q̇| > "
        f"{RUNAWAY_SPEED:g} rad/s)",
    ]
    if finite:
        worst_p1 = max(finite, key=lambda o: o.max_p1_drift)
        worst_tau = max(finite, key=lambda o: o.max_tau_osc)
        lines.append(
            f"worst |p1 − p1(0)|: {worst_p1.max_p1_drift:.3g} kg·m²/s (case {worst_p1.seed}); "
            f"worst ‖τ_osc‖: {worst_tau.max_tau_osc:.3g} N·m (case {worst_tau.seed})"
        )
    for o in outcomes:
        if not o.converged:
            lines.append(
                f"  case {o.seed} (N = {o.n}): final ‖e‖ {o.final_error:.3g} m "
                f"(start {o.start_error:.3g}, max {o.max_error:.3g}), "
                f"max |q̇| {o.max_dq:.3g} rad/s, min σ {o.min_sigma:.3g}: {o.diagnosis()}"
            )
    return "\n".join(lines)
