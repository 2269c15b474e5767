"""Plan a rig run on the model: accept it, replace a far step by a trajectory, or refuse it.

:func:`plan_run` preflights the requested run
(:func:`~pa_osc.hardware.preflight_model.simulate_run`). When a step to a far set-point
fails, it tries in turn, each checked by the same preflight:

1. a minimum-jerk task-space move to the same target (:class:`~pa_osc.core.tasks.MinimumJerk`)
   tracked by the inverse-dynamics law: the shortest of a few durations that passes with
   its torques inside the box (a slower move asks for smaller torques);
2. a path planned in the motors' joint space (:mod:`pa_osc.hardware.joint_paths`), which
   chooses the posture the arm arrives in.

The first that passes is taken (:attr:`Plan.note` says which). When none does, the run is
refused and :attr:`Plan.suggestions` lists what would pass, each checked by preflight: the
other law, the nearest target on the segment towards the requested one, a waypoint.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from pa_osc.config.rig import RigConfig
from pa_osc.core.tasks import MinimumJerk, SetPoint, Task, Waypoints
from pa_osc.hardware.joint_paths import JointPathTask, plan_joint_paths
from pa_osc.hardware.preflight_model import Verdict, describe_task, simulate_run

__all__ = ["EXIT_REFUSED", "Plan", "Suggestion", "plan_run"]

EXIT_REFUSED = 3
"""Exit status of ``pa-osc rig run`` when preflight refuses the run."""

SETTLE = 1.5
"""Time [s] a planned move leaves at the end of the run to settle."""
MOVE_DURATIONS = (1.0, 2.0, 3.0, 5.0)
"""Minimum-jerk durations tried [s], shortest first."""
PATH_DURATIONS = (2.0, 3.5, 5.0)
"""Joint-path move durations tried [s], shortest first."""
TORQUE_SHARE = 0.95
"""A move is timed so that its peak |u| stays below this share of the torque box (the
shortest such duration is taken). A move that saturates is not taken even when its model
run passes: on the twin two such moves ended 19 and 37 mm off where the model said 6 and
16 mm — with the torques at the box the outcome changes from one duration to the next."""


class Suggestion(NamedTuple):
    """A run that passed preflight instead of a refused one.

    Attributes:
        text: what to give on the command line (one sentence).
        verdict: its preflight (``verdict.task``, ``verdict.law``).
    """

    text: str
    verdict: Verdict


@dataclass(frozen=True)
class Plan:
    """The outcome of :func:`plan_run`.

    Attributes:
        accepted: the verdict of the run to make (its ``task`` and ``law``), or None.
        requested: the verdict of the run as requested.
        note: what the planner did ("" when the request passed as it is).
        suggestions: when refused, what would pass (each checked by preflight).
        checked: how many model runs the plan took.
        elapsed: wall time of the plan in [s].
    """

    accepted: Verdict | None
    requested: Verdict
    note: str
    suggestions: tuple[Suggestion, ...]
    checked: int
    elapsed: float

    @property
    def ok(self) -> bool:
        """True when a run passed preflight."""
        return self.accepted is not None

    def refusal(self) -> str:
        """The refusal message (``preflight: …``), with what would pass."""
        v = self.requested
        lines = [
            f"preflight: refused {describe_task(v.task)} with the {v.law.upper()} law: {v.reason}"
        ]
        if self.note:
            lines.append(f"preflight: also tried {self.note}")
        if self.suggestions:
            lines += [f"preflight: would pass: {s.text}" for s in self.suggestions]
        else:
            lines.append(
                "preflight: nothing nearby passes; start from another posture (--q0 on the "
                "twin) or pick a target in the map of `pa-osc rig plan`"
            )
        return "\n".join(lines)


def _target(task: Task) -> np.ndarray | None:
    return np.asarray(task.target, float) if isinstance(task, SetPoint) else None


def plan_run(
    config: RigConfig,
    q0: Sequence[float],
    task: Task,
    duration: float,
    *,
    law: str = "pd",
    record: bool = False,
    suggest: bool = True,
) -> Plan:
    """Preflight ``task`` from ``q0`` [rad] for ``duration`` [s]; plan around a far step.

    Args:
        config: the rig.
        q0: the measured start [rad].
        task: the requested reference (a :class:`SetPoint` gets the fallbacks).
        duration: the run's length [s].
        law: the requested law, ``pd`` or ``id``.
        record: keep the accepted model run as a rollout (``rig plan`` draws it).
        suggest: when refused, search what would pass.
    """
    start = time.perf_counter()
    checked = 0

    def check(candidate: Task, which: str) -> Verdict:
        nonlocal checked
        checked += 1
        return simulate_run(config, q0, candidate, duration, law=which, record=record)

    requested = check(task, law)
    if requested.ok:
        return Plan(requested, requested, "", (), checked, time.perf_counter() - start)
    goal = _target(task)
    if goal is None:
        return Plan(None, requested, "", (), checked, time.perf_counter() - start)
    x0 = config.robot.ee_position(np.asarray(q0, float))
    tried = []
    chosen = None  # the shortest passing move with its torques off the box
    for span in (T for T in MOVE_DURATIONS if duration - SETTLE >= T):
        verdict = check(MinimumJerk(x0, goal, 0.0, span), "id")
        if verdict.ok and verdict.peak_torque <= TORQUE_SHARE:
            chosen = verdict
            break
    if chosen is not None:
        note = f"the step failed preflight; taking {describe_task(chosen.task)} (ID law)"
        return Plan(chosen, requested, note, (), checked, time.perf_counter() - start)
    tried.append("minimum-jerk moves of " + ", ".join(f"{T:g}" for T in MOVE_DURATIONS) + " s")
    paths = plan_joint_paths(config, np.asarray(q0, float), goal, keep=3)
    for path in paths:
        for span in (T for T in PATH_DURATIONS if duration - SETTLE >= T):
            planned = JointPathTask(config, np.asarray(q0, float), path, goal, span, config.period)
            verdict = check(planned, "id")
            if verdict.ok and verdict.peak_torque <= TORQUE_SHARE:
                note = (
                    f"the step failed preflight; taking a {span:g} s move along a joint-space "
                    f"path via (q2, q3) = ({path.knots[1][0]:+.2f}, {path.knots[1][1]:+.2f}) rad "
                    "(ID law)"
                )
                return Plan(verdict, requested, note, (), checked, time.perf_counter() - start)
    if paths:
        tried.append(f"{len(paths)} joint-space paths")
    suggestions: list[Suggestion] = []
    if suggest:
        suggestions = _suggest(config, q0, goal, duration, law, x0, paths, check)
    return Plan(
        None, requested, "; ".join(tried), tuple(suggestions), checked,
        time.perf_counter() - start,
    )  # fmt: skip


def _suggest(
    config: RigConfig,
    q0: Sequence[float],
    goal: np.ndarray,
    duration: float,
    law: str,
    x0: np.ndarray,
    paths: list,
    check: object,
) -> list[Suggestion]:
    """What would pass instead of a refused step, each checked by preflight."""
    run = check  # (task, law) -> Verdict
    out: list[Suggestion] = []
    other = "id" if law == "pd" else "pd"
    verdict = run(SetPoint(goal), other)  # type: ignore[operator]
    if verdict.ok:
        out.append(
            Suggestion(f"the same step with the {other.upper()} law (--law {other})", verdict)
        )
    span = min(2.0, max(0.5, duration - SETTLE))
    best = None
    lo, hi = 0.0, 1.0
    for _ in range(6):  # bisection on the segment x0 → goal, step then move at each point
        mid = 0.5 * (lo + hi)
        point = x0 + mid * (goal - x0)
        passed = run(SetPoint(point), law)  # type: ignore[operator]
        if not passed.ok:
            passed = run(MinimumJerk(x0, point, 0.0, span), "id")  # type: ignore[operator]
        if passed.ok:
            lo, best = mid, (point, passed)
        else:
            hi = mid
    if best is not None:
        point, passed = best
        how = "a step" if isinstance(passed.task, SetPoint) else f"a {span:g} s move"
        text = (
            f"the nearest target on the way, {lo * 100:.0f} % of the distance: "
            f"--target={point[0]:.4f},{point[1]:.4f} ({how}, ends "
            f"{passed.final_error * 1e3:.1f} mm from it)"
        )
        out.append(Suggestion(text, passed))
    for path in paths[:1]:
        q_via = np.array([q0[0], *path.knots[1]])
        via = config.robot.ee_position(q_via)
        if not np.all(np.isfinite(via)):
            continue
        half = max(1.0, (duration - SETTLE) / 2)
        task = Waypoints(np.array([0.0, half, 2 * half]), np.array([x0, via, goal]))
        passed = run(task, "id")  # type: ignore[operator]
        if passed.ok:
            text = (
                f"a waypoint: a task file with {describe_task(task)} at 0, {half:g}, "
                f"{2 * half:g} s (--task, ID law)"
            )
            out.append(Suggestion(text, passed))
    return out
