"""The paper's four simulation cases (§IV): run them and compare with the published figures.

``pa-osc paper`` prints the table; :func:`run_cases` returns it as data for
notebooks. Each case is a YAML file in ``configs/scenarios/``; a variant of a case
is a separate, named file (``<case>_exact.yaml`` for the exact-realization QP).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pa_osc.errors import ConfigError
from pa_osc.simulation.rollout import Rollout

__all__ = [
    "CASES",
    "CaseResult",
    "available_variants",
    "evaluate",
    "format_comparison",
    "format_table",
    "missed_cases",
    "run_case",
    "run_cases",
    "select_cases",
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


def available_variants(scenario_dir: str | os.PathLike[str]) -> dict[str, list[str]]:
    """Variant suffix → the paper cases that have a file ``<case><suffix>.yaml``.

    ``""`` is the paper's QP form (the case file itself); suffixes start with ``_``.
    """
    folder = Path(scenario_dir)
    found: dict[str, list[str]] = {}
    # longest case first: pa2_stabilization_x is a variant of pa2_stabilization, not pa2_
    for case in sorted(CASES, key=len, reverse=True):
        for path in sorted(folder.glob(f"{case}*.yaml")):
            suffix = path.stem[len(case) :]
            if suffix and not suffix.startswith("_"):
                continue
            if any(path.stem.startswith(other) for other in CASES if len(other) > len(case)):
                continue
            found.setdefault(suffix, []).append(case)
    return {s: sorted(cases, key=CASES.index) for s, cases in sorted(found.items())}


def _describe_variants(variants: Iterable[str]) -> str:
    return ", ".join("'' (the paper's QP)" if v == "" else repr(v) for v in variants) or "none"


def select_cases(scenario_dir: str | os.PathLike[str], suffixes: Iterable[str]) -> list[str]:
    """The scenario names to run: each case in each variant that has a file, no repeats.

    Args:
        scenario_dir: folder of the case files.
        suffixes: variant suffixes, e.g. ``["", "_exact"]``; repeats are dropped.

    Raises:
        ConfigError: the folder is missing, a suffix has no file for any case (the
            message lists the variants that exist), or nothing is left to run.
    """
    folder = Path(scenario_dir)
    if not folder.is_dir():
        raise ConfigError(
            f"{folder} is not a folder of scenario files; give --scenarios a folder that "
            f"holds {CASES[0]}.yaml and the other cases, or leave it out for the shipped ones"
        )
    wanted = list(dict.fromkeys(s.strip() for s in suffixes))
    variants = available_variants(folder)
    if not variants:
        raise ConfigError(
            f"{folder} holds none of the paper's case files ({', '.join(CASES)}, as .yaml); "
            "give --scenarios a folder that does, or leave it out for the shipped ones"
        )
    unknown = [s for s in wanted if s not in variants]
    if unknown or not wanted:
        raise ConfigError(
            f"variant {_describe_variants(unknown)} has no case file in {folder}; the "
            f"variants that exist there: {_describe_variants(variants)} (e.g. --variants ,_exact)"
        )
    return [f"{case}{suffix}" for case in CASES for suffix in wanted if case in variants[suffix]]


def run_cases(
    scenario_dir: str | os.PathLike[str],
    names: Sequence[str],
    *,
    workers: int = 1,
    out_dir: str | os.PathLike[str] | None = None,
    on_result: Callable[[CaseResult], None] | None = None,
) -> list[CaseResult]:
    """Run the scenario files ``<scenario_dir>/<name>.yaml`` (in parallel if ``workers`` > 1).

    Args:
        scenario_dir: folder of the scenario files.
        names: scenario file stems, run in this order (results come back in it).
        workers: processes; 1 runs in this process.
        out_dir: if given, each case's rollout (``.npz``) and figure (``.png``) go here.
        on_result: called with each result as soon as its case finishes (progress).
    """
    paths = [str(Path(scenario_dir) / f"{name}.yaml") for name in names]
    if workers <= 1 or len(paths) <= 1:
        results = []
        for path in paths:
            results.append(run_case(path, out_dir))
            if on_result is not None:
                on_result(results[-1])
        return results
    import multiprocessing

    from pa_osc.sweep.lifeline import die_with_parent

    context = multiprocessing.get_context("spawn")
    done: dict[int, CaseResult] = {}
    with ProcessPoolExecutor(
        max_workers=min(workers, len(paths)),
        mp_context=context,
        initializer=die_with_parent,  # a killed `pa-osc paper` leaves no worker behind
        initargs=(os.getpid(),),
    ) as pool:
        futures = {pool.submit(run_case, path, out_dir): i for i, path in enumerate(paths)}
        try:
            for future in as_completed(futures):
                done[futures[future]] = future.result()
                if on_result is not None:
                    on_result(done[futures[future]])
        except BaseException:  # a stop signal: run no further case (workers die with us)
            pool.shutdown(wait=False, cancel_futures=True)
            raise
    return [done[i] for i in range(len(paths))]


def missed_cases(results: Sequence[CaseResult]) -> list[str]:
    """The paper cases that missed their goal in every variant that was run."""
    met: dict[str, bool] = {}
    for r in results:
        case = next((c for c in sorted(CASES, key=len, reverse=True) if r.name.startswith(c)), "")
        met[case] = met.get(case, False) or r.meets_goal
    return [case for case in CASES if met.get(case) is False]


def _cell(text: str) -> str:
    """``text`` safe inside a Markdown table cell (``|`` escaped)."""
    return text.replace("|", "\\|")


def format_table(results: Sequence[CaseResult]) -> str:
    """A Markdown table: case, metric, the paper's figure, ours, goal met, extras."""
    titles = (
        "scenario",
        "metric",
        "paper",
        "ours",
        "‖e‖ at 10 s",
        "goal",
        "max |u| / limit [N·m]",
        "max |p1|",
        "joints in range",
    )
    lines = [
        "| " + " | ".join(_cell(t) for t in titles) + " |",
        "|" + "---|" * len(titles),
    ]
    for r in results:
        torques = ", ".join(
            f"{u:.2f}/{lim:g}" for u, lim in zip(r.max_abs_u, r.limits, strict=True)
        )
        in_range = "–" if r.joints_in_range is None else ("yes" if r.joints_in_range else "no")
        metric = "final ‖e‖" if r.metric == "final_error" else "max ‖e‖, last 5 s"
        lines.append(
            f"| {r.name} | {metric} | {r.bound:.2e} m | {r.value:.2e} m | {r.error_at_10s:.2e} m "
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
        lines.append(f"| {case} | {metric} | {first.bound:.2e} m | " + " | ".join(cells) + " |")
    return "\n".join(lines)
