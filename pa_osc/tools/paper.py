"""The paper's four simulation cases (§IV): run them and compare with the published figures.

``pa-osc paper`` prints the table; :func:`run_cases` returns it as data for
notebooks. Each case is a YAML file in ``configs/scenarios/``; a variant of a case
is a separate, named file (``<case>_exact.yaml`` for the exact-realization QP).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pa_osc.simulation.rollout import Rollout

__all__ = [
    "CASES",
    "CaseResult",
    "evaluate",
    "format_comparison",
    "format_table",
    "run_case",
    "run_cases",
]

CASES = ("pa2_stabilization", "pa2_tracking", "pa3_stabilization", "pa3_tracking")
"""The paper's cases, by scenario file stem."""

TRACKING_WINDOW = 5.0
"""Tracking errors are judged over the last this many seconds [s]."""


@dataclass(frozen=True)
class CaseResult:
    """One scenario's numbers next to the paper's.

    Attributes:
        name: scenario name.
        metric: ``final_error`` (stabilization) or ``max_error_last_5s`` (tracking).
        value: our value of that metric in [m].
        bound: the paper's figure in [m].
        error_at_10s: ‖e‖ at t = 10 s in [m].
        start_error: ‖e‖ at t = 0 in [m].
        max_abs_u: max |u| per motor in [N·m].
        limits: |u| limit per motor in [N·m].
        max_abs_p1: max |p1| over the run.
        joints_in_range: for a secondary joint-range task, whether those joints stayed
            inside their ranges throughout (None without one).
        max_abs_q: max |q_i| per joint in [rad].
        wall_time: simulation wall time in [s].
    """

    name: str
    metric: str
    value: float
    bound: float
    error_at_10s: float
    start_error: float
    max_abs_u: tuple[float, ...]
    limits: tuple[float, ...]
    max_abs_p1: float
    joints_in_range: bool | None
    max_abs_q: tuple[float, ...] = field(default=())
    wall_time: float = 0.0

    @property
    def torques_in_limits(self) -> bool:
        """Every |u| within its limit (to 1e-9 N·m)."""
        return all(u <= lim + 1e-9 for u, lim in zip(self.max_abs_u, self.limits, strict=True))

    @property
    def meets_goal(self) -> bool:
        """Metric within the paper's figure, torques in limits, joints in range."""
        return (
            self.value <= self.bound
            and self.torques_in_limits
            and self.joints_in_range is not False
        )


def evaluate(rollout: Rollout, metric: str, bound: float, secondary: object = None) -> CaseResult:
    """Score ``rollout`` on the paper's ``metric`` against ``bound`` [m]."""
    if metric == "final_error":
        value = rollout.final_error()
    elif metric == "max_error_last_5s":
        value = rollout.max_error_over_last(TRACKING_WINDOW)
    else:
        raise ValueError(f"unknown metric {metric!r}")
    in_range = None
    if secondary is not None:
        joints = list(secondary.joints)  # type: ignore[attr-defined]
        lower = np.asarray(secondary.lower)  # type: ignore[attr-defined]
        upper = np.asarray(secondary.upper)  # type: ignore[attr-defined]
        q = rollout.q[:, joints]
        in_range = bool(np.all(q >= lower) and np.all(q <= upper))
    limits = rollout.meta.get("torque_limits") or [[], []]
    return CaseResult(
        name=str(rollout.meta.get("scenario", "")),
        metric=metric,
        value=value,
        bound=bound,
        error_at_10s=rollout.error_at(10.0),
        start_error=float(rollout.err[0]),
        max_abs_u=tuple(float(v) for v in rollout.max_abs_u()),
        limits=tuple(float(v) for v in limits[1]),
        max_abs_p1=rollout.max_abs_p1(),
        joints_in_range=in_range,
        max_abs_q=tuple(float(v) for v in np.max(np.abs(rollout.q), axis=0)),
        wall_time=float(rollout.meta.get("wall_time", 0.0)),
    )


def run_case(
    path: str | os.PathLike[str], out_dir: str | os.PathLike[str] | None = None
) -> CaseResult:
    """Simulate one scenario file and score it; optionally save its rollout and figure."""
    from pa_osc.config.scenario import Scenario
    from pa_osc.simulation.simulate import simulate

    scenario = Scenario.from_yaml(path)
    rollout = simulate(scenario)
    paper = scenario.paper
    result = evaluate(
        rollout, str(paper["metric"]), float(paper["bound"]), secondary=scenario.secondary
    )
    if out_dir is not None:
        from pa_osc.viz.plots import plot_rollout

        out = Path(out_dir)
        rollout.save(out / f"{scenario.name}.npz")
        plot_rollout(rollout, out / f"{scenario.name}.png")
    return result


def run_cases(
    scenario_dir: str | os.PathLike[str],
    names: Sequence[str],
    *,
    workers: int = 1,
    out_dir: str | os.PathLike[str] | None = None,
) -> list[CaseResult]:
    """Run the scenario files ``<scenario_dir>/<name>.yaml`` (in parallel if ``workers`` > 1)."""
    paths = [str(Path(scenario_dir) / f"{name}.yaml") for name in names]
    if workers <= 1:
        return [run_case(path, out_dir) for path in paths]
    import multiprocessing

    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        return list(pool.map(run_case, paths, [out_dir] * len(paths)))


def format_table(results: Sequence[CaseResult]) -> str:
    """A Markdown table: case, metric, the paper's figure, ours, goal met, extras."""
    header = (
        "| scenario | metric | paper | ours | ‖e‖ at 10 s | goal | max |u| / limit [N·m] "
        "| max |p1| | joints in range |\n"
        "|---|---|---|---|---|---|---|---|---|"
    )
    lines = [header]
    for r in results:
        torques = ", ".join(
            f"{u:.2f}/{lim:g}" for u, lim in zip(r.max_abs_u, r.limits, strict=True)
        )
        in_range = "–" if r.joints_in_range is None else ("yes" if r.joints_in_range else "no")
        metric = "final ‖e‖" if r.metric == "final_error" else "max ‖e‖, last 5 s"
        lines.append(
            f"| {r.name} | {metric} | {r.bound:.3g} m | {r.value:.2e} m | {r.error_at_10s:.2e} m "
            f"| {'met' if r.meets_goal else 'missed'} | {torques} | {r.max_abs_p1:.1e} "
            f"| {in_range} |"
        )
    return "\n".join(lines)


def format_comparison(results: Sequence[CaseResult]) -> str:
    """A Markdown table with one row per paper case: its figure, then ours per variant."""
    by_name = {r.name: r for r in results}
    suffixes: list[str] = []
    for r in results:
        for case in CASES:
            if r.name.startswith(case):
                suffix = r.name[len(case) :]
                if suffix not in suffixes:
                    suffixes.append(suffix)
    titles = [("paper QP" if s == "" else f"`{s}`") for s in suffixes]
    lines = [
        "| case | metric | paper's figure | " + " | ".join(f"ours, {t}" for t in titles) + " |",
        "|---|---|---|" + "---|" * len(suffixes),
    ]
    for case in CASES:
        rows = [by_name.get(f"{case}{s}") for s in suffixes]
        first = next((r for r in rows if r is not None), None)
        if first is None:
            continue
        metric = "final ‖e‖" if first.metric == "final_error" else "max ‖e‖, last 5 s"
        cells = [
            "–" if r is None else f"{r.value:.2e} m {'✓' if r.meets_goal else '✗'}" for r in rows
        ]
        lines.append(f"| {case} | {metric} | {first.bound:.3g} m | " + " | ".join(cells) + " |")
    return "\n".join(lines)
